# Ego vehicle sensors (topic /vehicle/state, 100 Hz). Wheel order: FL, FR, RL, RR.

std_msgs/Header header
float64 speed             # vehicle reference speed from the wheel speeds [m/s], >= 0 forward
float64 acceleration      # longitudinal accelerometer [m/s^2], + forward; includes g*sin(grade)
float64 grade             # road grade estimate [rad], + uphill
float64[4] wheel_speed    # wheel angular speeds [rad/s], + rolling forward
float64 drive_torque      # drive torque at the wheels, as the powertrain reports it [N m]
bool standstill           # true when all wheels have stopped
