# Current alert state of every watched (order, mode) pair; published on every
# level change, reliable and transient-local so late joiners see the state.

std_msgs/Header header
uint8 worst_level
geared_rotor_monitor_msgs/CriticalSpeedAlert[] alerts
