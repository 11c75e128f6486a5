# True internal states of the simulated plant (topic /plant/truth, 1 kHz). For analysis only:
# no controller subscribes to it. Wheel order: FL, FR, RL, RR; circuits: 0 = FL+RR, 1 = FR+RL.

std_msgs/Header header
float64[4] wheel_pressure       # wheel-cylinder pressures [Pa], gauge
float64 mc_pressure             # master-cylinder pressure [Pa], gauge
float64[2] circuit_pressure     # pressure between change-over valve and inlet valves [Pa]
float64 rod_position            # output-rod travel [m]
float64 rod_speed               # output-rod speed [m/s]
float64 motor_speed             # motor speed [rad/s]
float64 current_q               # q-axis current [A]
float64 current_d               # d-axis current [A]
float64 voltage_q               # q-axis voltage [V]
float64 voltage_d               # d-axis voltage [V]
float64 motor_torque            # electromagnetic torque [N m]
float64 friction_force          # friction on the output rod, transmission-equivalent [N]
float64 hydraulic_force         # master-cylinder pressure x piston area [N]
float64 pedal_force             # driver pedal force [N]
float64[4] wheel_slip           # longitudinal slip (v - omega r)/v [-], > 0 braking
float64[4] brake_torque         # brake torque applied at each wheel [N m]
float64[4] tyre_force           # longitudinal tyre force [N], + forward
bool[4] inlet_closed            # HCU inlet valve closed (ABS hold/dump)
bool[4] outlet_open             # HCU outlet valve open (ABS dump)
float64[2] accumulator_volume   # fluid in the low-pressure accumulators [m^3]
bool pump_on                    # HCU return pump running
float64 vehicle_speed           # ego speed [m/s]
float64 vehicle_acceleration    # ego acceleration [m/s^2], + forward
float64 vehicle_position        # ego front bumper position along the road [m]
float64 lead_position           # lead vehicle rear position [m]
float64 lead_speed              # lead vehicle speed [m/s]
float64 gap                     # lead rear - ego front [m]
float64 road_mu                 # road adhesion coefficient [-]
float64 grade                   # road grade [rad], + uphill
float64 electrical_energy       # electrical energy into the motor since start [J]
uint8 fault                     # injected fault, PlantFault code (see ebooster_plant README)
