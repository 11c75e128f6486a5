# The radar's selected target in the ego lane (topic /vehicle/radar, 20 Hz).

std_msgs/Header header
bool valid                # false: no target, or the measurement dropped out
uint32 track_id           # target identity; changes on a cut-in or a new target
float64 range             # distance from the ego front bumper to the target's rear [m]
float64 range_rate        # d(range)/dt [m/s]; > 0 the gap opens
