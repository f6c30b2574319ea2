# Alert state of one (order, mode) pair.

uint8 LEVEL_OK=0
uint8 LEVEL_WARN=1
uint8 LEVEL_ERROR=2
uint8 LEVEL_STALE=3

string order
uint32 mode_index
uint8 level
uint8 previous_level
bool changed                      # this pair's level changed with this message
float64 speed_rpm
float64 critical_speed_rpm
float64 speed_margin_percent
float64 frequency_separation_percent
string message                    # one line a person reads
