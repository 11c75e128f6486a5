# State of the ACC planner (topic /acc/status, 20 Hz).

uint8 STATE_CRUISE=0      # no relevant target: hold the set speed
uint8 STATE_FOLLOW=1      # follow the target at the time gap
uint8 STATE_STOPPING=2    # bringing the car to a stop behind the target
uint8 STATE_HOLD=3        # at standstill, brake held
uint8 STATE_RESUME=4      # driving off after a stop

std_msgs/Header header
uint8 state               # one of STATE_*
float64 set_speed         # driver's set speed [m/s]
float64 time_gap          # selected time gap [s]
float64 desired_gap       # standstill distance + time_gap * speed [m]
float64 acceleration_request  # control-law output before the envelope [m/s^2], + forward
float64 acceleration_command  # after the ISO envelope (deceleration and jerk limits) [m/s^2]
float64 time_to_collision # range / closing speed [s]; +inf when the gap does not close
bool takeover_request     # ACC authority is not enough: the driver (or AEB) must brake
