# geared_rotor_monitor_msgs: the interface package of geared_rotor_monitor.
# The .msg files are the repository's top-level msg/*.msg, copied next to this
# file by launch_scripts/build_workspace.sh; nothing here lists them by hand.
cmake_minimum_required(VERSION 3.16)
project(geared_rotor_monitor_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

file(GLOB msg_files RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}/msg/*.msg")
list(SORT msg_files)
if(NOT msg_files)
  message(FATAL_ERROR "no msg/*.msg next to ${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists.txt")
endif()

rosidl_generate_interfaces(${PROJECT_NAME}
  ${msg_files}
  DEPENDENCIES builtin_interfaces std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
