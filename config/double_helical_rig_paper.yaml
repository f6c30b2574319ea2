# The seed paper's rig calibrated to its Table 2 (12 nodes, 5000 rpm, 600 N·m) by
# `geared_rotor_monitor calibrate` with config/calibration/double_helical_rig_paper.targets.yaml:
# 16 parameters within plausibility bounds, the 19 Table 2 modes and "no other mode below
# 615 Hz" (a clear band), best of 96 starts (seed 21; start 73 won, cost 2.457e-2, converged
# after 361 iterations). Start: the previous calibration (9 parameters, five modes below
# Table 2's first) with an output thrust stiffness z_z added; "was" in each mark is that
# start. Bearing damping c = tau * k (tau fitted, docs/decisions/analysis-0002-paper-conventions.md).
# It does NOT reproduce Table 2 to 1 %: tests/physics/paper_calibrated.rs holds the values reached.
# Re-running the same command on this file returns it (start 0 is already the minimum).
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
      - length_mm: 100.00000000000004  # calibrated (was 165, bounds [100, 200], AT BOUND)
        outer_diameter_mm: 68.48355603411773  # calibrated (was 65.18603786174987, bounds [40, 70])
        inner_diameter_mm: 36.0  # calibrated (was 34, bounds [10, 36], AT BOUND)
      - length_mm: 60
        outer_diameter_mm: 68.48355603411773  # calibrated (was 65.18603786174987, bounds [40, 70])
        inner_diameter_mm: 36.0  # calibrated (was 34, bounds [10, 36], AT BOUND)
      - length_mm: 100.00000000000004  # calibrated (was 165, bounds [100, 200], AT BOUND)
        outer_diameter_mm: 68.48355603411773  # calibrated (was 65.18603786174987, bounds [40, 70])
        inner_diameter_mm: 36.0  # calibrated (was 34, bounds [10, 36], AT BOUND)
      - length_mm: 60
        outer_diameter_mm: 45
        inner_diameter_mm: 32
  - name: output
    material: steel
    elements:
      - length_mm: 60
        outer_diameter_mm: 55
        inner_diameter_mm: 40
      - length_mm: 100.00000000000004  # calibrated (was 165, bounds [100, 200], AT BOUND)
        outer_diameter_mm: 74.81355640419933  # calibrated (was 57.477052460490704, bounds [45, 80])
        inner_diameter_mm: 38.71279075805805  # calibrated (was 40, bounds [10, 40])
      - length_mm: 60
        outer_diameter_mm: 74.81355640419933  # calibrated (was 57.477052460490704, bounds [45, 80])
        inner_diameter_mm: 38.71279075805805  # calibrated (was 40, bounds [10, 40])
      - length_mm: 100.00000000000004  # calibrated (was 165, bounds [100, 200], AT BOUND)
        outer_diameter_mm: 74.81355640419933  # calibrated (was 57.477052460490704, bounds [45, 80])
        inner_diameter_mm: 38.71279075805805  # calibrated (was 40, bounds [10, 40])
      - length_mm: 80
        outer_diameter_mm: 55
        inner_diameter_mm: 40
disks:
  - name: input coupling
    at:
      shaft: input
      node: 0
    width_mm: 30
    outer_diameter_mm: 136.8197333096682  # calibrated (was 144.25262086144375, bounds [60, 200])
    inner_diameter_mm: 55
  - name: output coupling
    at:
      shaft: output
      node: 5
    width_mm: 35
    outer_diameter_mm: 168.12636740351132  # calibrated (was 141.41168791049134, bounds [75, 220])
    inner_diameter_mm: 70
bearings:
  - name: input A
    at:
      shaft: input
      node: 1
    stiffness:
      x_x: 2000000000.0  # calibrated (was 935643007.1937087, bounds [50000000, 2000000000], AT BOUND)
      y_y: 2000000000.0  # calibrated (was 935643007.1937087, bounds [50000000, 2000000000], AT BOUND)
      x_y: 10000000.0
      y_x: -10000000.0
      rx_rx: 255676.7311847132  # calibrated (was 1000, bounds [1000, 1000000])
      ry_ry: 255676.7311847132  # calibrated (was 1000, bounds [1000, 1000000])
    damping:
      factor_of_stiffness_s: 0.00023510915090584883  # calibrated (was 0.00022626736958360566, bounds [0.0001, 0.0004])
  - name: "input B (journal + thrust)"
    at:
      shaft: input
      node: 4
    stiffness:
      x_x: 2000000000.0  # calibrated (was 935643007.1937087, bounds [50000000, 2000000000], AT BOUND)
      y_y: 2000000000.0  # calibrated (was 935643007.1937087, bounds [50000000, 2000000000], AT BOUND)
      x_y: 10000000.0
      y_x: -10000000.0
      rx_rx: 255676.7311847132  # calibrated (was 1000, bounds [1000, 1000000])
      ry_ry: 255676.7311847132  # calibrated (was 1000, bounds [1000, 1000000])
      z_z: 10000000000.0  # calibrated (was 10000000000, bounds [100000000, 10000000000], AT BOUND)
    damping:
      factor_of_stiffness_s: 0.00023510915090584883  # calibrated (was 0.00022626736958360566, bounds [0.0001, 0.0004])
  - name: output C
    at:
      shaft: output
      node: 1
    stiffness:
      x_x: 912117521.2434559  # calibrated (was 596846435.9356313, bounds [50000000, 2000000000])
      y_y: 912117521.2434559  # calibrated (was 596846435.9356313, bounds [50000000, 2000000000])
      x_y: -15000000.0
      y_x: 15000000.0
      rx_rx: 255676.7311847132  # calibrated (was 1000, bounds [1000, 1000000])
      ry_ry: 255676.7311847132  # calibrated (was 1000, bounds [1000, 1000000])
      z_z: 2745437554.051818  # calibrated (was 1000000000, bounds [100000000, 10000000000])
    damping:
      factor_of_stiffness_s: 0.00023510915090584883  # calibrated (was 0.00022626736958360566, bounds [0.0001, 0.0004])
  - name: output D
    at:
      shaft: output
      node: 4
    stiffness:
      x_x: 912117521.2434559  # calibrated (was 596846435.9356313, bounds [50000000, 2000000000])
      y_y: 912117521.2434559  # calibrated (was 596846435.9356313, bounds [50000000, 2000000000])
      x_y: -15000000.0
      y_x: 15000000.0
      rx_rx: 255676.7311847132  # calibrated (was 1000, bounds [1000, 1000000])
      ry_ry: 255676.7311847132  # calibrated (was 1000, bounds [1000, 1000000])
    damping:
      factor_of_stiffness_s: 0.00023510915090584883  # calibrated (was 0.00022626736958360566, bounds [0.0001, 0.0004])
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
      body_bore_diameter_mm: 81.15195459076446  # calibrated (was 150, bounds [60, 190])
    normal_module_mm: 3.0
    normal_pressure_angle_deg: 20.0
    helix_angle_deg: 25.0
    hand_a: right
    face_width_mm: 30.0
    center_line_angle_deg: 0.0
    stiffness:
      model: constant
      stiffness_n_per_m: 113538302.87773694  # calibrated (was 201853492.85768893, bounds [100000000, 700000000])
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
