# The single-shaft rotor of config/single_shaft_rotor.yaml with the support
# features of the bearing section: both journals on flexible pedestals, journal A
# with added mass that follows a speed table, and a midspan seal with negative
# direct stiffness (small enough that the machine stays statically stable).
# Used by the fast-vs-dense solver checks; all values are illustrative.
name: single-shaft rotor on pedestals with a seal
reference_shaft: rotor

materials:
  steel: { youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7800 }

shafts:
  - name: rotor
    material: steel
    elements:             # file nodes: 0 bearing A, 1 disk 1, 2 disk 2, 3 bearing B, 4 overhang end
      - { length_mm: 300, outer_diameter_mm: 60, subdivide: 3 }
      - { length_mm: 400, outer_diameter_mm: 70, subdivide: 3 }
      - { length_mm: 300, outer_diameter_mm: 60, subdivide: 3 }
      - { length_mm: 150, outer_diameter_mm: 50 }

disks:
  - { name: impeller 1, at: { shaft: rotor, node: 1 }, width_mm: 60, outer_diameter_mm: 400, inner_diameter_mm: 70 }
  - { name: impeller 2, at: { shaft: rotor, node: 2 }, width_mm: 60, outer_diameter_mm: 400, inner_diameter_mm: 70 }
  - { name: coupling hub, at: { shaft: rotor, node: 4 }, mass_kg: 8.0, diametral_inertia_kg_m2: 0.02, polar_inertia_kg_m2: 0.035 }

bearings:
  - name: journal A
    at: { shaft: rotor, node: 0 }
    speed_table:
      - speed_rpm: 0
        stiffness: { x_x: 5.0e7, y_y: 7.0e7, x_y: 1.0e7, y_x: -1.0e7, z_z: 2.0e8 }
        damping: { x_x: 5.0e4, y_y: 6.0e4 }
        mass: { x_x: 2.0, y_y: 2.5 }
      - speed_rpm: 9000
        stiffness: { x_x: 6.0e7, y_y: 8.0e7, x_y: 1.5e7, y_x: -1.5e7, z_z: 2.0e8 }
        damping: { x_x: 4.0e4, y_y: 5.0e4 }
        mass: { x_x: 4.0, y_y: 5.0 }
    pedestal:
      mass_kg: 60
      stiffness: { x_x: 2.0e8, y_y: 3.0e8 }
      damping: { x_x: 2.0e4, y_y: 2.0e4 }
  - name: journal B
    at: { shaft: rotor, node: 3 }
    stiffness: { x_x: 5.0e7, y_y: 7.0e7, x_y: 1.0e7, y_x: -1.0e7 }
    damping: { x_x: 5.0e4, y_y: 6.0e4 }
    mass: { x_x: 1.5, y_y: 1.5 }
    pedestal:
      mass_kg: 45
      stiffness: { x_x: 1.5e8, y_y: 2.5e8, x_y: 1.0e7, y_x: 1.0e7 }
  - name: seal
    at: { shaft: rotor, node: 2 }
    stiffness: { x_x: -4.0e6, y_y: -4.0e6, x_y: 2.0e6, y_x: -2.0e6 }
    damping: { x_x: 3.0e3, y_y: 3.0e3 }

operating:
  min_speed_rpm: 3000
  max_continuous_speed_rpm: 9000
  trip_speed_rpm: 9900
  rated_load_nm: 0

excitation:
  mesh_harmonics: []
  shaft_orders: [1, 2]
