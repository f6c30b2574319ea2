# Seed paper, Table 2 (12-node column, 5000 rpm, 600 N·m): the targets `calibrate` fitted
# config/double_helical_rig_paper.yaml to. Plausibility bounds are the parameter bounds.
operating: { speed_rpm: 5000, load_nm: 600 }
options: { max_iterations: 400, pairing: frequency, starts: 96, seed: 21 }
parameters:
  - { path: "bearings[0].stiffness.x_x", also: ["bearings[0].stiffness.y_y", "bearings[1].stiffness.x_x", "bearings[1].stiffness.y_y"], lower: 5.0e7, upper: 2.0e9 }
  - { path: "bearings[2].stiffness.x_x", also: ["bearings[2].stiffness.y_y", "bearings[3].stiffness.x_x", "bearings[3].stiffness.y_y"], lower: 5.0e7, upper: 2.0e9 }
  - { path: "bearings[0].damping.factor_of_stiffness_s", also: ["bearings[1].damping.factor_of_stiffness_s", "bearings[2].damping.factor_of_stiffness_s", "bearings[3].damping.factor_of_stiffness_s"], lower: 1.0e-4, upper: 4.0e-4 }
  - { path: "gear_sets[0].stiffness.stiffness_n_per_m", lower: 1.0e8, upper: 7.0e8 }
  - { path: "shafts[0].elements[1].outer_diameter_mm", also: ["shafts[0].elements[2].outer_diameter_mm", "shafts[0].elements[3].outer_diameter_mm"], lower: 40, upper: 70 }
  - { path: "shafts[1].elements[1].outer_diameter_mm", also: ["shafts[1].elements[2].outer_diameter_mm", "shafts[1].elements[3].outer_diameter_mm"], lower: 45, upper: 80 }
  - { path: "bearings[1].stiffness.z_z", lower: 1.0e8, upper: 1.0e10 }
  - { path: "disks[0].outer_diameter_mm", lower: 60, upper: 200 }
  - { path: "disks[1].outer_diameter_mm", lower: 75, upper: 220 }
  - { path: "bearings[2].stiffness.z_z", lower: 1.0e8, upper: 1.0e10 }
  - { path: "gear_sets[0].gear_b.body_bore_diameter_mm", lower: 60, upper: 190 }
  - { path: "bearings[0].stiffness.rx_rx", also: ["bearings[0].stiffness.ry_ry", "bearings[1].stiffness.rx_rx", "bearings[1].stiffness.ry_ry", "bearings[2].stiffness.rx_rx", "bearings[2].stiffness.ry_ry", "bearings[3].stiffness.rx_rx", "bearings[3].stiffness.ry_ry"], lower: 1.0e3, upper: 1.0e6 }
  - { path: "shafts[0].elements[1].length_mm", also: ["shafts[0].elements[3].length_mm"], lower: 100, upper: 200 }
  - { path: "shafts[1].elements[1].length_mm", also: ["shafts[1].elements[3].length_mm"], lower: 100, upper: 200 }
  - { path: "shafts[0].elements[1].inner_diameter_mm", also: ["shafts[0].elements[2].inner_diameter_mm", "shafts[0].elements[3].inner_diameter_mm"], lower: 10, upper: 36 }
  - { path: "shafts[1].elements[1].inner_diameter_mm", also: ["shafts[1].elements[2].inner_diameter_mm", "shafts[1].elements[3].inner_diameter_mm"], lower: 10, upper: 40 }
targets:
  - { name: nothing below mode 1, clear_band_hz: [1, 615], slots: 8, weight: 3 }
  - { name: T2 mode 1, frequency_hz: 624.1, damping_ratio: 0.0171, damping_weight: 0.05, overdamped: false }
  - { name: T2 mode 2, frequency_hz: 652.9, overdamped: true }
  - { name: T2 mode 3, frequency_hz: 663.4, overdamped: true }
  - { name: T2 mode 4, frequency_hz: 699.1, overdamped: true }
  - { name: T2 mode 5, frequency_hz: 743.5, overdamped: true }
  - { name: T2 mode 6, frequency_hz: 758.1, damping_ratio: 0.0340, damping_weight: 0.05, overdamped: false }
  - { name: T2 mode 7, frequency_hz: 771.3, damping_ratio: 0.0337, damping_weight: 0.05, overdamped: false }
  - { name: T2 mode 8, frequency_hz: 796.9, damping_ratio: 0.0322, damping_weight: 0.05, overdamped: false }
  - { name: T2 mode 9, frequency_hz: 797.0, damping_ratio: 0.0319, damping_weight: 0.05, overdamped: false }
  - { name: T2 mode 10, frequency_hz: 835.8, damping_ratio: 0.0359, damping_weight: 0.05, overdamped: false }
  - { name: T2 mode 11, frequency_hz: 856.1, overdamped: true }
  - { name: T2 mode 12, frequency_hz: 859.9, overdamped: true }
  - { name: T2 mode 13, frequency_hz: 990.1, overdamped: true }
  - { name: T2 mode 14, frequency_hz: 991.5, overdamped: true }
  - { name: T2 mode 15, weight: 3, frequency_hz: 1965.4, damping_ratio: 0.0017, damping_weight: 0.05, overdamped: false }
  - { name: T2 mode 16, frequency_hz: 2063.1, damping_ratio: 0.1088, damping_weight: 0.05, overdamped: false }
  - { name: T2 mode 17, frequency_hz: 2142.2, damping_ratio: 0.1105, damping_weight: 0.05, overdamped: false }
  - { name: T2 mode 18, frequency_hz: 2151.1, damping_ratio: 0.0926, damping_weight: 0.05, overdamped: false }
  - { name: T2 mode 19, frequency_hz: 2474.5, damping_ratio: 0.0761, damping_weight: 0.05, overdamped: false }
