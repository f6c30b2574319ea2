//! Mesh-stiffness maps (todo).
