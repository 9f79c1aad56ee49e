# sim: worlds, geometry, robots, controllers, sensors, recording. Depends on engine core types.
add_library(pipeslam_sim
  world/world.cpp
  world/world_loader.cpp
  world/network_validation.cpp
  geometry/junction_cut.cpp
  geometry/network_summary.cpp
  geometry/pipe_mesh.cpp
  geometry/room_mesh.cpp
  geometry/route_path.cpp
  geometry/ray_caster.cpp
  geometry/world_geometry.cpp
  geometry/route_wall.cpp
  cad/cad_mesh.cpp
  cad/network_extraction.cpp
  robot/diff_drive_robot.cpp
  control/pan_head.cpp
  control/follower_controller.cpp
  control/extension_limit.cpp
  control/separation_tracker.cpp
  control/creep_coordinator.cpp
  sensors/imu_model.cpp
  sensors/noise_presets.cpp
  sensors/wheel_encoder.cpp
  sensors/slip_model.cpp
  sensors/ultrasonic_sensor.cpp
  sensors/gps_receiver.cpp
  sensors/broadcast_channel.cpp
  sensors/lidar_sensor.cpp
  simulator.cpp
)
target_include_directories(pipeslam_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(pipeslam_sim PRIVATE
  PIPESLAM_SOURCE_ASSETS="${PROJECT_SOURCE_DIR}/assets")
find_package(assimp REQUIRED)
target_link_libraries(pipeslam_sim
  PUBLIC pipeslam_engine Eigen3::Eigen
  PRIVATE yaml-cpp embree assimp::assimp pipeslam_warnings)
