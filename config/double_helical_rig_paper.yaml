# The seed paper's rig calibrated to its Table 2 (12 nodes) by `geared_rotor_monitor calibrate`
# (targets: config/calibration/double_helical_rig_paper.targets.yaml). Start: the bundled
# config/double_helical_rig.yaml with a constant mean mesh stiffness, bearing damping
# c = tau * k (tau a fitted parameter, see docs/decisions/analysis-0002-paper-conventions.md),
# thrust stiffness 5e9 N/m, refined by a first fit on the oscillating modes, then this fit
# on all 19 Table 2 modes. It does NOT reproduce Table 2 to 1 %: see the decision record
# and tests/paper_calibrated.rs for the values reached. Every fitted value is marked.
name: "double-helical rig (seed paper, 12 nodes)"
description: "Seed paper rig. Dimensions, bearing coefficients and gear geometry other than the pinion's 31 teeth are assumptions; see the comments.\n"
reference_shaft: input
materials:
  steel:
    youngs_modulus_pa: 210000000000.0
    poisson_ratio: 0.3
    density_kg_m3: 7800
shafts:
  - name: input
    material: steel
    elements:
      - length_mm: 80
        outer_diameter_mm: 45
        inner_diameter_mm: 32
      - length_mm: 165
        outer_diameter_mm: 65.18603786174987  # calibrated (was 66.78915987810707, bounds [40, 70])
        inner_diameter_mm: 34
      - length_mm: 60
        outer_diameter_mm: 65.18603786174987  # calibrated (was 66.78915987810707, bounds [40, 70])
        inner_diameter_mm: 34
      - length_mm: 165
        outer_diameter_mm: 65.18603786174987  # calibrated (was 66.78915987810707, bounds [40, 70])
        inner_diameter_mm: 34
      - length_mm: 60
        outer_diameter_mm: 45
        inner_diameter_mm: 32
  - name: output
    material: steel
    elements:
      - length_mm: 60
        outer_diameter_mm: 55
        inner_diameter_mm: 40
      - length_mm: 165
        outer_diameter_mm: 57.477052460490704  # calibrated (was 57.766873113330185, bounds [45, 80])
        inner_diameter_mm: 40
      - length_mm: 60
        outer_diameter_mm: 57.477052460490704  # calibrated (was 57.766873113330185, bounds [45, 80])
        inner_diameter_mm: 40
      - length_mm: 165
        outer_diameter_mm: 57.477052460490704  # calibrated (was 57.766873113330185, bounds [45, 80])
        inner_diameter_mm: 40
      - length_mm: 80
        outer_diameter_mm: 55
        inner_diameter_mm: 40
disks:
  - name: input coupling
    at:
      shaft: input
      node: 0
    width_mm: 30
    outer_diameter_mm: 144.25262086144375  # calibrated (was 136.88318199875502, bounds [60, 200])
    inner_diameter_mm: 55
  - name: output coupling
    at:
      shaft: output
      node: 5
    width_mm: 35
    outer_diameter_mm: 141.41168791049134  # calibrated (was 138.5291556316732, bounds [75, 220])
    inner_diameter_mm: 70
bearings:
  - name: input A
    at:
      shaft: input
      node: 1
    stiffness:
      x_x: 935643007.1937087  # calibrated (was 662842263.8590717, bounds [50000000, 1000000000])
      y_y: 935643007.1937087  # calibrated (was 662842263.8590717, bounds [50000000, 1000000000])
      x_y: 10000000.0
      y_x: -10000000.0
      rx_rx: 1000.0
      ry_ry: 1000.0
    damping:
      factor_of_stiffness_s: 0.00022626736958360566  # calibrated (was 0.0002, bounds [0.0001, 0.0004])
  - name: "input B (journal + thrust)"
    at:
      shaft: input
      node: 4
    stiffness:
      x_x: 935643007.1937087  # calibrated (was 662842263.8590717, bounds [50000000, 1000000000])
      y_y: 935643007.1937087  # calibrated (was 662842263.8590717, bounds [50000000, 1000000000])
      x_y: 10000000.0
      y_x: -10000000.0
      rx_rx: 1000.0
      ry_ry: 1000.0
      z_z: 10000000000.0  # calibrated (was 10000000000, bounds [100000000, 10000000000], AT BOUND)
    damping:
      factor_of_stiffness_s: 0.00022626736958360566  # calibrated (was 0.0002, bounds [0.0001, 0.0004])
  - name: output C
    at:
      shaft: output
      node: 1
    stiffness:
      x_x: 596846435.9356313  # calibrated (was 837756390.7971077, bounds [50000000, 1000000000])
      y_y: 596846435.9356313  # calibrated (was 837756390.7971077, bounds [50000000, 1000000000])
      x_y: -15000000.0
      y_x: 15000000.0
      rx_rx: 1500.0
      ry_ry: 1500.0
    damping:
      factor_of_stiffness_s: 0.00022626736958360566  # calibrated (was 0.0002, bounds [0.0001, 0.0004])
  - name: output D
    at:
      shaft: output
      node: 4
    stiffness:
      x_x: 596846435.9356313  # calibrated (was 837756390.7971077, bounds [50000000, 1000000000])
      y_y: 596846435.9356313  # calibrated (was 837756390.7971077, bounds [50000000, 1000000000])
      x_y: -15000000.0
      y_x: 15000000.0
      rx_rx: 1500.0
      ry_ry: 1500.0
    damping:
      factor_of_stiffness_s: 0.00022626736958360566  # calibrated (was 0.0002, bounds [0.0001, 0.0004])
gear_sets:
  - name: A
    type: double_helical
    gear_a:
      shaft: input
      teeth: 31
      nodes:
        - 2
        - 3
      body_bore_diameter_mm: 34
    gear_b:
      shaft: output
      teeth: 67
      nodes:
        - 2
        - 3
      body_bore_diameter_mm: 150
    normal_module_mm: 3.0
    normal_pressure_angle_deg: 20.0
    helix_angle_deg: 25.0
    hand_a: right
    face_width_mm: 30.0
    center_line_angle_deg: 0.0
    stiffness:
      model: constant
      stiffness_n_per_m: 201853492.85768893  # calibrated (was 210694055.60838798, bounds [100000000, 1500000000])
    damping:
      ratio: 0.05
    variation:
      peak_to_peak_fraction: 0.15
      helix_stagger_fraction: 0.0
    backlash_um: 50
operating:
  min_speed_rpm: 2000
  max_continuous_speed_rpm: 5000
  trip_speed_rpm: 5500
  upper_margin_from: max_continuous
  rated_load_nm: 600
excitation:
  mesh_harmonics:
    - 1
    - 2
  shaft_orders:
    - 1
    - 2
