# A worked example of `calibrate`: the journal bearings' stiffness of
# config/single_shaft_rotor.yaml fitted to six measured lateral modes at standstill.
# The "measurements" are synthetic: the modes of that file with k_xx = 6.5e7 N/m and
# k_yy = 8.4e7 N/m in both bearings (the file has 5.0e7 and 7.0e7), rounded to 0.01 Hz,
# so a good fit finds those two values again.
operating: { speed_rpm: 0, load_nm: 0 }
options: { max_iterations: 40, pairing: mac }
parameters:
  - { path: "bearings[0].stiffness.x_x", also: ["bearings[1].stiffness.x_x"], lower: 1.0e7, upper: 5.0e8 }
  - { path: "bearings[0].stiffness.y_y", also: ["bearings[1].stiffness.y_y"], lower: 1.0e7, upper: 5.0e8 }
targets:
  - { name: first bending forward, frequency_hz: 48.31, kind: lateral, whirl: forward }
  - { name: first bending backward, frequency_hz: 48.53, kind: lateral, whirl: backward }
  - { name: second bending forward, frequency_hz: 143.90, kind: lateral, whirl: forward }
  - { name: second bending backward, frequency_hz: 145.19, kind: lateral, whirl: backward }
  - { name: third bending forward, frequency_hz: 217.99, kind: lateral, whirl: forward }
  - { name: third bending backward, frequency_hz: 238.13, kind: lateral, whirl: backward }
