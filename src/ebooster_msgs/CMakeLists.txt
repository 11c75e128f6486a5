cmake_minimum_required(VERSION 3.16)
project(ebooster_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/DecelerationCommand.msg"
  "msg/PressureTarget.msg"
  "msg/MotorCommand.msg"
  "msg/BoosterState.msg"
  "msg/VehicleState.msg"
  "msg/RadarTarget.msg"
  "msg/DriveCommand.msg"
  "msg/AccStatus.msg"
  "msg/PlantTruth.msg"
  "msg/LockstepAck.msg"
  DEPENDENCIES std_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
