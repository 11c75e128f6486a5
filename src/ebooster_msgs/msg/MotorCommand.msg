# q-axis current reference from the pressure controller to the motor drive (topic
# /ebooster/motor_cmd), with the parts of the cascade that make it:
#   current_ref = current_inertia + current_feedback + current_friction + current_load
# (paper: I* = i_qc1 + i_qref + i_qef; the hydraulic-load part is kept apart here).

uint8 MODE_IDLE=0         # released, no braking
uint8 MODE_ACTIVE=1       # active braking (ADAS request)
uint8 MODE_PASSIVE=2      # passive braking (driver pedal, boost characteristic)
uint8 MODE_BLENDED=3      # driver and ADAS both request; the stronger wins
uint8 MODE_ABS=4          # HCU's ABS is active: the booster holds, it does not fight the valves
uint8 MODE_HOLD=5         # standstill hold
uint8 MODE_FAULT=6        # controller detected a fault: zero current, HCU backup takes over

# the plausibility monitor's level, latched until the controller restarts
uint8 MONITOR_OK=0            # booster and sensors trusted
uint8 MONITOR_PRESSURE_OFF=1  # pressure sensor not trusted: position control on the PV curve
uint8 MONITOR_BOOSTER_OFF=2   # booster not trusted: zero current, the HCU brakes

# the component the monitor found faulty, latched (the latest detection; ebooster_control's
# monitor.Fault is the table these mirror)
uint8 FAULT_NONE=0
uint8 FAULT_DRIVE=1                    # the drive reports DRIVE_FAULT
uint8 FAULT_ANGLE_SENSOR=2             # rotor angle sensor
uint8 FAULT_DRIVE_TORQUE=3             # torque deficit: a lost phase or the drive stage
uint8 FAULT_PRESSURE_SENSOR_DROPOUT=4  # MC pressure sensor reads ~0
uint8 FAULT_PRESSURE_SENSOR_STUCK=5    # MC pressure sensor frozen while the rod moves
uint8 FAULT_PRESSURE_SENSOR_DRIFT=6    # MC pressure reading drifts off the PV curve
uint8 FAULT_INLET_VALVE_STUCK=7        # an inlet valve shut (stiffer circuit): level stays OK
uint8 FAULT_PV_OFFSET=8                # PV offset beyond its limit: sensor offset or hydraulics

std_msgs/Header header
builtin_interfaces/Time state_stamp  # stamp of the /ebooster/state sample this answers
uint32 state_seq          # sequence number of that sample
float64 current_ref       # I*, q-axis current reference [A]; > 0 pushes the output rod forward
float64 current_inertia   # i_qc1, inertia compensation [A]
float64 current_feedback  # i_qref, output of the speed loop [A]
float64 current_friction  # i_qef, load-dependent friction compensation [A]
float64 current_load      # hydraulic load compensation (pressure x piston area) [A]
float64 pressure_ref      # pressure being tracked after rate limiting [Pa]
float64 target_pressure   # the pressure target this command serves [Pa]: the controller's last
                          # /ebooster/pressure_target, 0 when released or before the first one
                          # arrives (the HCU hands no brake back to commands serving another)
float64 position_ref      # output-rod travel reference [m], from the PV feed-forward + PID
float64 position_ff       # feed-forward part of position_ref (nominal PV curve) [m]
float64 speed_ref         # motor speed reference [rad/s]
uint8 mode                # one of MODE_*
bool saturated            # true when the current limit clipped current_ref
uint8 monitor_level       # one of MONITOR_* (the inverse model stops learning unless OK)
uint8 monitor_fault       # one of FAULT_*
