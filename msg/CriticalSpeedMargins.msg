# All watched (order, mode) separations at the current operating point.

std_msgs/Header header
float64 speed_rpm                 # reference (input) shaft speed
float64 speed_trend_rpm_per_s     # filtered rate of change of speed_rpm
float64 load_nm
uint8 worst_level                 # worst CriticalSpeedMargin.level
float64 critical_speeds_load_nm   # load the critical speeds below were searched at (a load
                                  # bucket's centre: this load's, or a neighbour's while this
                                  # one's search is pending), N·m; NaN when none judged them
bool critical_search_pending      # the search for this load has not ended: critical speeds
                                  # from a neighbouring load, or coverage WARNs, until it does
geared_rotor_monitor_msgs/CriticalSpeedMargin[] margins
