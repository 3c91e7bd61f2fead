# dcm_walking: one ROS 2 package that defines its messages (rosidl, CMake only) and ships Rust
# executables built with cargo (they speak DDS through ros2-client and need no ROS libraries).
# 3.18: find_program(... REQUIRED).
cmake_minimum_required(VERSION 3.18)
project(dcm_walking NONE)
enable_language(C CXX)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

# Messages: the same msg/*.msg the Rust structs in src/ros/msg.rs mirror field by field.
file(GLOB _msg_files RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS msg/*.msg)
list(SORT _msg_files)
rosidl_generate_interfaces(${PROJECT_NAME}
  ${_msg_files}
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

# The Rust executables, built in release mode into the build tree by cargo. The Cargo.toml at the
# top is a workspace: the package `dcm_walking` (src/: the ROS adapter and dcm_walking_node), the
# package `dcm_walking_tools` (tools/: the dcm_walking tool and mock_estimator) and their
# dependency `dcm_walking_core` (core/: the pure core), which cargo builds along.
# The target runs on every build (cargo itself decides, incrementally, whether anything changed): a custom
# command with OUTPUTs and no DEPENDS would never rerun after a Rust source changed. BYPRODUCTS
# names the binaries for the install rule and for Ninja.
find_program(CARGO_EXECUTABLE cargo REQUIRED)
set(_cargo_target_dir "${CMAKE_CURRENT_BINARY_DIR}/cargo")
set(_rust_bins dcm_walking_node mock_estimator dcm_walking)
set(_rust_outputs "")
foreach(_bin IN LISTS _rust_bins)
  list(APPEND _rust_outputs "${_cargo_target_dir}/release/${_bin}")
endforeach()
add_custom_target(${PROJECT_NAME}_rust ALL
  COMMAND "${CARGO_EXECUTABLE}" build --release --locked --package dcm_walking --package dcm_walking_tools --bins
          --manifest-path "${CMAKE_CURRENT_SOURCE_DIR}/Cargo.toml"
          --target-dir "${_cargo_target_dir}"
  BYPRODUCTS ${_rust_outputs}
  WORKING_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}"
  COMMENT "cargo build --release (dcm_walking executables; incremental)"
  USES_TERMINAL
  VERBATIM
)

# ros2 run / launch_ros look for executables in lib/<package>.
install(PROGRAMS ${_rust_outputs} DESTINATION lib/${PROJECT_NAME})
install(DIRECTORY launch config DESTINATION share/${PROJECT_NAME})

ament_export_dependencies(rosidl_default_runtime)
ament_package()
