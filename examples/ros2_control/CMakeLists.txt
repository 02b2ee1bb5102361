# The iivs ros2_control plugin. Not built by the iivs project (no ROS 2 there): see README.md.
# IIVS_ROOT is the iivs checkout; its static library is built first with
#   cargo build --release -p iivs-capi     (gives target/release/libiivs_capi.a)
cmake_minimum_required(VERSION 3.16)
project(iivs_ros2_control LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(IIVS_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../.." CACHE PATH "the iivs checkout")

find_package(ament_cmake REQUIRED)
find_package(controller_interface REQUIRED)
find_package(hardware_interface REQUIRED)
find_package(pluginlib REQUIRED)
find_package(rclcpp REQUIRED)
find_package(rclcpp_lifecycle REQUIRED)
find_package(geometry_msgs REQUIRED)

add_library(iivs_capi STATIC IMPORTED)
set_target_properties(iivs_capi PROPERTIES
  IMPORTED_LOCATION "${IIVS_ROOT}/target/release/libiivs_capi.a"
  INTERFACE_INCLUDE_DIRECTORIES "${IIVS_ROOT}/capi/include")

add_library(iivs_ros2_control SHARED src/iivs_controller.cpp)
target_include_directories(iivs_ros2_control PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
# The Rust static library needs the C runtime's threads, dl and libm.
target_link_libraries(iivs_ros2_control PRIVATE iivs_capi pthread dl m)
ament_target_dependencies(iivs_ros2_control
  controller_interface hardware_interface pluginlib rclcpp rclcpp_lifecycle geometry_msgs)
pluginlib_export_plugin_description_file(controller_interface iivs_controller_plugin.xml)

install(TARGETS iivs_ros2_control
  ARCHIVE DESTINATION lib LIBRARY DESTINATION lib RUNTIME DESTINATION bin)
install(DIRECTORY include/ DESTINATION include)
ament_package()
