# mission: the mission library that the CLI, the server and the tests share. A world and a seed
# in, a run folder out: the two missions (cooperative, baseline) with their recordings, the
# replays, the map and estimator reports, the pictures, report.json, planning and CAD import.
# It never includes the CLI's headers (app/).
add_library(pipeslam_mission
  mission_runner.cpp
  estimator_settings.cpp
  mission_setup.cpp
  replay.cpp
  estimator_report.cpp
  map_report.cpp
  run_folder.cpp
  world_info.cpp
  run_job.cpp
  quality_verdict.cpp
  mission_plan.cpp
  run_scene_loader.cpp
  run_pictures.cpp
  inspection_report.cpp
  cad_world.cpp
)
target_include_directories(pipeslam_mission PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pipeslam_mission
  PUBLIC pipeslam_sim pipeslam_web pipeslam_render pipeslam_mapping pipeslam_engine nlohmann_json::nlohmann_json
  PRIVATE pipeslam_warnings)
