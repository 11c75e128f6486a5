# Drive request from the ACC to the powertrain (topic /vehicle/drive_cmd).

std_msgs/Header header
float64 torque            # requested drive torque summed at the driven wheels [N m], >= 0
