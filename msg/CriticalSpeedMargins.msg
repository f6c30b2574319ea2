# All watched (order, mode) separations at the current operating point.

std_msgs/Header header
float64 speed_rpm                 # reference (input) shaft speed
float64 speed_trend_rpm_per_s     # filtered rate of change of speed_rpm
float64 load_nm
uint8 worst_level                 # worst CriticalSpeedMargin.level
geared_rotor_monitor_msgs/CriticalSpeedMargin[] margins
