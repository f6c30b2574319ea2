# The 300-DOF single-shaft rotor of the ROSS comparison (benches/peer/ross_compare.py,
# MODELS["single"]), as its our_yaml() writes it; regenerate with
# python -c 'import sys; sys.path.insert(0, "benches/peer"); from ross_compare import *; print(our_yaml(MODELS["single"]), end="")'
name: ROSS peer single-shaft rotor
reference_shaft: s
materials:
  steel: { youngs_modulus_pa: 210000000000.0, shear_modulus_pa: 80769230769.23077, density_kg_m3: 7800.0 }
shafts:
  - name: s
    material: steel
    elements:
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
      - { length_mm: 30.612244897959183, outer_diameter_mm: 50.0 }
disks:
  - { name: d0, at: { shaft: s, node: 16 }, mass_kg: 20.0, diametral_inertia_kg_m2: 0.15, polar_inertia_kg_m2: 0.28 }
  - { name: d1, at: { shaft: s, node: 33 }, mass_kg: 15.0, diametral_inertia_kg_m2: 0.1, polar_inertia_kg_m2: 0.18 }
bearings:
  - { name: b0, at: { shaft: s, node: 0 }, stiffness: { x_x: 10000000.0, y_y: 12000000.0, z_z: 100000000.0 } }
  - { name: b1, at: { shaft: s, node: 49 }, stiffness: { x_x: 10000000.0, y_y: 12000000.0 } }
operating: { min_speed_rpm: 0, max_continuous_speed_rpm: 6000, trip_speed_rpm: 6600 }
excitation: { mesh_harmonics: [], shaft_orders: [] }
