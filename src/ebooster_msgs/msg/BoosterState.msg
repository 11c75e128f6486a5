# Sensor readings of the electronic brake booster and HCU (topic /ebooster/state, 1 kHz).
# Sensors only: quantised, noisy and one sample late, as the real parts are.

uint8 DRIVE_OK=0          # motor drive follows the current reference
uint8 DRIVE_WATCHDOG=1    # no motor command for longer than the watchdog time: zero current
uint8 DRIVE_FAULT=2       # booster failed (injected fault): motor off

std_msgs/Header header
uint32 seq                # sample counter, increments by one per sample
float64 motor_angle       # motor shaft angle [rad], mechanical, from the rotor angle sensor
float64 motor_speed       # motor shaft speed [rad/s], from the angle sensor
float64 current_q         # measured q-axis current [A]
float64 current_d         # measured d-axis current [A]
float64 rod_travel        # output-rod travel from its rest position [m], travel sensor
float64 pedal_travel      # input-rod (pedal) travel [m], travel sensor
float64 mc_pressure       # master-cylinder pressure [Pa], gauge, pressure sensor
float64 bus_voltage       # supply voltage at the drive [V]
uint8 drive_state         # one of DRIVE_*
bool abs_active           # HCU reports ABS regulation on at least one wheel
bool backup_active        # HCU pump is building pressure in place of the booster
