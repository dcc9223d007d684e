cmake_minimum_required(VERSION 3.8)
project(urts_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(nav_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Task.msg"
  "msg/TaskArray.msg"
  "msg/TargetDetection.msg"
  "msg/TargetDetectionArray.msg"
  "msg/BehaviorState.msg"
  "msg/AgentStatus.msg"
  "msg/FaultEstimate.msg"
  "msg/ControllerStatus.msg"
  "msg/MissionStatus.msg"
  "msg/ContactState.msg"
  "msg/ActuatorCommand.msg"
  "msg/MotionFailure.msg"
  "msg/StepAdjustment.msg"
  "msg/StepAdjustmentResult.msg"
  "srv/ManageTask.srv"
  "action/ComputePathToPose.action"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs nav_msgs trajectory_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
