# Target brake pressure from the inverse model to the pressure controller and to the HCU's
# backup path (topic /ebooster/pressure_target).

uint8 MODE_RELEASE=0      # no braking request: release to zero pressure
uint8 MODE_ACTIVE=1       # active braking: follow `pressure`
uint8 MODE_HOLD=2         # standstill hold: keep at least `pressure`
uint8 MODE_FALLBACK=3     # command source lost: hold, then ramp out (see the inverse model README)

std_msgs/Header header
float64 pressure          # target wheel-cylinder pressure [Pa], gauge, >= 0
float64 deceleration      # deceleration this pressure is expected to give [m/s^2], >= 0 brakes
float64 deceleration_request  # arbitrated request before the adhesion limit [m/s^2]
uint8 mode                # one of MODE_*
uint8 source              # DecelerationCommand.SOURCE_* that won arbitration
bool adhesion_limited     # true when the request exceeded the nominal adhesion limit
