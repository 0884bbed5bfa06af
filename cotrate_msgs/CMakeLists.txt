cmake_minimum_required(VERSION 3.8)
project(cotrate_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

# msg/Score.msg is also the schema text COTRATE writes for /cotrate/score in its MCAP
# outputs (adapters/src/ros2_msgs/cotrate_msgs.rs includes this file).
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Score.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
