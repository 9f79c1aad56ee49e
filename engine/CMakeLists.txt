# engine: estimation, evaluation and their core types. Depends on nothing of ours.
add_library(pipeslam_engine
  core/types.cpp
  core/measurement_checks.cpp
  core/atomic_file.cpp
  core/lidar_geometry.cpp
  core/triangle_mesh.cpp
  core/thread_priority.cpp
  odometry/dead_reckoning.cpp
  odometry/dead_reckoning_estimator.cpp
  eval/tum_io.cpp
  eval/trajectory_metrics.cpp
  io/recording.cpp
  io/recording_blocks.cpp
  io/ply_header.cpp
  io/ply_reader.cpp
  io/glb_reader.cpp
  estimation/imu_preintegration.cpp
  estimation/pipe_axis_fit.cpp
  estimation/robot_graph.cpp
  estimation/solve_checked.cpp
  estimation/block_cholesky.cpp
  estimation/block_levenberg_marquardt.cpp
  estimation/joint_window.cpp
  estimation/cooperative_estimator.cpp
)
target_include_directories(pipeslam_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# Ceres appears only in estimation/ headers; core types stay free of it.
# zlib: the recording's block checksums (CRC-32); zstd: its packed blocks (Debian libzstd-dev);
# nlohmann_json (header only): the GLB reader's JSON chunk.
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
# SuiteSparse's AMD (a Ceres dependency, Debian libsuitesparse-dev): the block Cholesky's ordering.
find_library(AMD_LIBRARY amd REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
target_link_libraries(pipeslam_engine PUBLIC Eigen3::Eigen Ceres::ceres
                      PRIVATE ZLIB::ZLIB PkgConfig::ZSTD ${AMD_LIBRARY} nlohmann_json::nlohmann_json pipeslam_warnings)

# Mapping and map evaluation: the only engine code that needs PCL, OctoMap and Embree. PCL's
# config drags all of VTK into the link line, so it stays private to this one target and out of
# every header.
find_package(PCL 1.13 REQUIRED COMPONENTS common io kdtree search features filters)
find_package(octomap REQUIRED)
add_library(pipeslam_mapping
  mapping/kd_tree.cpp
  mapping/voxel_map.cpp
  mapping/scan_projection.cpp
  mapping/pose_interpolation.cpp
  mapping/shaped_trajectory.cpp
  mapping/map_builder.cpp
  mapping/icp_odometry.cpp
  mapping/icp_peer_worker.cpp
  mapping/online_map_feed.cpp
  mapping/surface_mesh.cpp
  eval/map_quality.cpp
)
target_include_directories(pipeslam_mapping PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(pipeslam_mapping SYSTEM PRIVATE ${PCL_INCLUDE_DIRS} ${OCTOMAP_INCLUDE_DIRS})
target_compile_definitions(pipeslam_mapping PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(pipeslam_mapping
  PUBLIC pipeslam_engine
  PRIVATE ${PCL_COMMON_LIBRARIES} ${PCL_IO_LIBRARIES} ${PCL_KDTREE_LIBRARIES}
          ${PCL_SEARCH_LIBRARIES} ${PCL_FEATURES_LIBRARIES} ${PCL_FILTERS_LIBRARIES}
          ${OCTOMAP_LIBRARIES} embree pipeslam_warnings)
