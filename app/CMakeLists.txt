# app: the `pipeslam` command line. The library holds everything but main() so that tests can
# drive the same mission loop and commands.
add_library(pipeslam_app
  cli_args.cpp
  progress_bar.cpp
  mission_runner.cpp
  estimator_settings.cpp
  mission_setup.cpp
  replay.cpp
  estimator_report.cpp
  map_report.cpp
  run_folder.cpp
  world_info.cpp
  worlds_command.cpp
  simulate_command.cpp
  replay_command.cpp
  bench_command.cpp
  eval_command.cpp
  run_command.cpp
  run_job.cpp
  mission_plan.cpp
  run_scene_loader.cpp
  snapshot_command.cpp
  run_pictures.cpp
  render_command.cpp
  serve_command.cpp
  import_command.cpp
  cad_worker.cpp
)
target_include_directories(pipeslam_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pipeslam_app
  PUBLIC pipeslam_sim pipeslam_web pipeslam_render pipeslam_mapping pipeslam_engine nlohmann_json::nlohmann_json
  PRIVATE pipeslam_warnings)

add_executable(pipeslam main.cpp)
target_link_libraries(pipeslam PRIVATE pipeslam_app pipeslam_warnings)
