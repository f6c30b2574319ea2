# Modes of the geared rotor at the operating point the monitor last solved.

std_msgs/Header header        # stamp = time of the input sample that triggered the solve
float64 speed_rpm             # reference (input) shaft speed used for the solve
float64 load_nm               # input torque used for the solve
float64[] mesh_stiffness_n_per_m  # mean mesh stiffness per helix at this load, model order
bool solve_ok                 # false: the last solve failed and these modes are the last good ones
uint32 solve_count            # solves since start
geared_rotor_monitor_msgs/Mode[] modes
