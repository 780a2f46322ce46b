cmake_minimum_required(VERSION 3.16)
project(pioneer_push_predictor_interfaces C CXX)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(nav_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "srv/PredictPush.srv"
  "srv/ResetWorld.srv"
  "action/ExecutePush.action"
  DEPENDENCIES builtin_interfaces geometry_msgs nav_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

# Only needed for the PyPI wheels of ROS 2 (see the file); a no-op on a regular install.
# Called last, so that it also sees the targets rosidl_generate_interfaces imported.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
include(cmake/fix_python_include_dirs.cmake)
ppp_fix_python_include_dirs()
