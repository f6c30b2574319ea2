# A single-shaft overhung compressor rotor that uses the two element features:
# conical elements (a tapered shoulder, and the 1:10 taper seat of the impeller at
# the overhung end) and stacked sections (a stainless sleeve under the seal that is
# shrunk on hard enough to act with the shaft, and the impeller's aluminium hub
# shrink-fitted on the taper: mass and inertia, no stiffness). All values are
# illustrative; the impeller's wheel beyond its hub is a rigid disk.
name: tapered rotor with sleeve and shrink-fitted hub
reference_shaft: rotor

materials:
  steel: { youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7800 }
  stainless: { youngs_modulus_pa: 1.93e11, poisson_ratio: 0.29, density_kg_m3: 8000 }
  aluminium: { youngs_modulus_pa: 7.0e10, poisson_ratio: 0.33, density_kg_m3: 2700 }

shafts:
  - name: rotor
    material: steel
    elements:   # file nodes (element ends): 0 coupling end, 1 journal A, 2, 3 shoulder, 4 sleeve, 5 journal B, 6 hub, 7 tip
      - { length_mm: 120, outer_diameter_mm: 50, subdivide: 2 }
      - { length_mm: 80, outer_diameter_mm: 60, subdivide: 2 }
      - { length_mm: 420, outer_diameter_mm: 85, inner_diameter_mm: 30, subdivide: 6 }
      - { length_mm: 60, outer_diameter_mm: 85, outer_diameter_end_mm: 60, subdivide: 3 }      # tapered shoulder (cone)
      - length_mm: 100                                                                         # seal sleeve
        outer_diameter_mm: 60
        subdivide: 2
        layers:
          - { outer_diameter_mm: 72, inner_diameter_mm: 60, material: stainless, adds_stiffness: true }
      - { length_mm: 70, outer_diameter_mm: 60 }
      - length_mm: 120                                                                         # 1:10 taper seat with the impeller hub
        outer_diameter_mm: 60
        outer_diameter_end_mm: 48
        subdivide: 3
        layers:
          - { outer_diameter_mm: 150, inner_diameter_mm: 60, inner_diameter_end_mm: 48, material: aluminium, adds_stiffness: false }

disks:
  - { name: impeller wheel, at: { shaft: rotor, node: 7 }, mass_kg: 9.0, diametral_inertia_kg_m2: 0.09, polar_inertia_kg_m2: 0.16 }
  - { name: coupling hub, at: { shaft: rotor, node: 0 }, mass_kg: 4.0, diametral_inertia_kg_m2: 0.006, polar_inertia_kg_m2: 0.01 }

bearings:
  - name: journal A
    at: { shaft: rotor, node: 1 }
    stiffness: { x_x: 6.0e7, y_y: 8.0e7, x_y: 1.0e7, y_x: -1.0e7, z_z: 2.0e8 }
    damping: { x_x: 4.0e4, y_y: 5.0e4 }
  - name: journal B
    at: { shaft: rotor, node: 5 }
    stiffness: { x_x: 6.0e7, y_y: 8.0e7, x_y: 1.0e7, y_x: -1.0e7 }
    damping: { x_x: 4.0e4, y_y: 5.0e4 }

operating:
  min_speed_rpm: 4000
  max_continuous_speed_rpm: 11000
  trip_speed_rpm: 12100
  rated_load_nm: 0

excitation:
  mesh_harmonics: []
  shaft_orders: [1, 2]
