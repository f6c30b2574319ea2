//! Convergence study (todo).
