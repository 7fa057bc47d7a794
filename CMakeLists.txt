cmake_minimum_required(VERSION 3.10)
project(ezrassor_autonomy)

find_package(catkin REQUIRED COMPONENTS
  message_generation
  std_msgs
  geometry_msgs
  sensor_msgs
  nav_msgs
  actionlib_msgs
)

catkin_python_setup()

# Every .msg / .action in these folders is generated (no list to keep in sync).
add_message_files(DIRECTORY msg)
add_action_files(DIRECTORY action)
generate_messages(DEPENDENCIES std_msgs geometry_msgs sensor_msgs nav_msgs actionlib_msgs)

catkin_package(
  CATKIN_DEPENDS message_runtime std_msgs geometry_msgs sensor_msgs nav_msgs actionlib_msgs
)

# Node executables: every file in nodes/ (thin launchers that call a module's main()).
file(GLOB NODE_SCRIPTS RELATIVE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/nodes/*)
catkin_install_python(PROGRAMS ${NODE_SCRIPTS}
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

install(DIRECTORY launch urdf config msg action rviz
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
