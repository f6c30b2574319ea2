# Separation of one excitation order from one mode, at the current operating point.

uint8 LEVEL_OK=0
uint8 LEVEL_WARN=1
uint8 LEVEL_ERROR=2
uint8 LEVEL_STALE=3

string order                      # readable name, e.g. "mesh A 1x", "output shaft 1x"
float64 excitation_frequency_hz   # frequency of this order at the current speed
uint32 mode_index                 # index into ModalState.modes
float64 mode_frequency_hz
float64 frequency_separation_percent  # (f_mode - f_order) / f_order * 100
bool has_critical_speed           # the order line meets this mode's curve near the operating point
float64 critical_speed_rpm        # reference shaft speed of that crossing (NaN when none)
float64 speed_margin_percent      # (N_c - N) / N * 100 (NaN when none)
float64 required_margin_percent   # API 684 from the mode's amplification factor
float64 amplification_factor
float64 damping_ratio
string whirl
string kind
float64 time_to_critical_s        # at the current speed trend; +Inf when not approaching
uint8 level                       # LEVEL_* of this (order, mode)
