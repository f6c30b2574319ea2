# The 300-DOF spur gear pair of the ROSS comparison (benches/peer/ross_compare.py,
# MODELS["spur"]), as its our_yaml() writes it; regenerate with
# python -c 'import sys; sys.path.insert(0, "benches/peer"); from ross_compare import *; print(our_yaml(MODELS["spur"]), end="")'
name: ROSS peer spur gear pair
reference_shaft: pinion
materials:
  steel: { youngs_modulus_pa: 210000000000.0, shear_modulus_pa: 80769230769.23077, density_kg_m3: 7800.0 }
shafts:
  - name: pinion
    material: steel
    elements:
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
      - { length_mm: 25.0, outer_diameter_mm: 50.0 }
  - name: wheel
    material: steel
    elements:
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
      - { length_mm: 30.0, outer_diameter_mm: 65.0 }
disks:
  - { name: d0, at: { shaft: pinion, node: 4 }, mass_kg: 5.0, diametral_inertia_kg_m2: 0.01, polar_inertia_kg_m2: 0.018 }
  - { name: d1, at: { shaft: wheel, node: 20 }, mass_kg: 12.0, diametral_inertia_kg_m2: 0.05, polar_inertia_kg_m2: 0.09 }
  - { name: d2, at: { shaft: pinion, node: 12 }, mass_kg: 2.2, diametral_inertia_kg_m2: 0.0028, polar_inertia_kg_m2: 0.0045 }
  - { name: d3, at: { shaft: wheel, node: 12 }, mass_kg: 8.0, diametral_inertia_kg_m2: 0.017, polar_inertia_kg_m2: 0.032 }
bearings:
  - { name: b0, at: { shaft: pinion, node: 0 }, stiffness: { x_x: 50000000.0, y_y: 60000000.0, z_z: 100000000.0 }, damping: { x_x: 2000.0, y_y: 2000.0 } }
  - { name: b1, at: { shaft: pinion, node: 24 }, stiffness: { x_x: 50000000.0, y_y: 60000000.0 }, damping: { x_x: 2000.0, y_y: 2000.0 } }
  - { name: b2, at: { shaft: wheel, node: 0 }, stiffness: { x_x: 80000000.0, y_y: 90000000.0, z_z: 100000000.0 }, damping: { x_x: 3000.0, y_y: 3000.0 } }
  - { name: b3, at: { shaft: wheel, node: 24 }, stiffness: { x_x: 80000000.0, y_y: 90000000.0 }, damping: { x_x: 3000.0, y_y: 3000.0 } }
gear_sets:
  - name: A
    type: spur
    gear_a: { shaft: pinion, teeth: 30, nodes: [12] }
    gear_b: { shaft: wheel, teeth: 60, nodes: [12] }
    normal_module_mm: 3.0
    normal_pressure_angle_deg: 20.0
    helix_angle_deg: 0.0
    face_width_mm: 30.0
    center_line_angle_deg: 0.0
    drive: a_positive
    stiffness: { model: constant, stiffness_n_per_m: 400000000.0 }
operating: { min_speed_rpm: 0, max_continuous_speed_rpm: 6000, trip_speed_rpm: 6600 }
excitation: { mesh_harmonics: [], shaft_orders: [] }
