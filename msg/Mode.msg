# One natural mode of the geared rotor at the current operating point.
# Frequencies in Hz; energy shares are fractions of the mode's kinetic energy.

uint32 index                  # position in the list, sorted by frequency_hz
float64 frequency_hz          # undamped natural frequency |lambda|/(2 pi)
float64 damped_frequency_hz   # |Im(lambda)|/(2 pi); 0 for an overdamped root
float64 damping_ratio         # -Re(lambda)/|lambda|; 1 for an overdamped root
float64 log_dec               # 2 pi zeta / sqrt(1 - zeta^2); +Inf when overdamped
bool overdamped               # real eigenvalue
string whirl                  # forward | backward | mixed | none
float64 forward_fraction      # share of the lateral orbit that whirls forward, 0..1
string kind                   # lateral | axial | torsional | coupled | rigid_body
float64 lateral_energy        # share in x, y, theta_x, theta_y
float64 axial_energy          # share in z
float64 torsional_energy      # share in theta_z
