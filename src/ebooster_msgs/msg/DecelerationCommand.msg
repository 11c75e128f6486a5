# A braking request from an ADAS stack to the brake actuator (topic /ebooster/decel_cmd).
#
# header.stamp: when the request was made (sender's clock; in real-time runs the graph's sim time
#   starts at the wall-clock epoch, so a stack's system time is comparable). A zero stamp means
#   "now": it is accepted and counted in the inverse model's diagnostics.
# header.frame_id: "base_link" or empty; any other frame is rejected.

# Command sources, in falling priority when two requests are equally strong.
uint8 SOURCE_EXTERNAL=0   # another ADAS stack, a command-line tool
uint8 SOURCE_ACC=1        # this project's acc_planner
uint8 SOURCE_EMERGENCY=2  # an emergency-braking function (may exceed ACC's comfort envelope)

std_msgs/Header header
float64 deceleration      # requested deceleration [m/s^2]; >= 0, positive slows the car down
uint8 source              # one of SOURCE_*
string source_id          # name of the sending stack; must be on the inverse model's allow-list
bool is_defined_jerk_limit  # true: jerk_limit applies to this request, false: the node's default
float64 jerk_limit        # largest rate of change of the deceleration [m/s^3]; > 0
