# app: the `pipeslam` command line: argument parsing, the progress bar and one file per
# command over the mission library (mission/). The library holds everything but main() so that
# tests can drive the commands.
# The CAD importer's child process: both sides of its protocol. Its own small executable
# (assimp, no VTK or PCL) starts in milliseconds where `pipeslam` itself takes 0.36 s to load.
add_library(pipeslam_cad_worker cad_worker.cpp)
target_include_directories(pipeslam_cad_worker PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pipeslam_cad_worker PUBLIC pipeslam_sim PRIVATE pipeslam_warnings)
add_executable(pipeslam-cad-worker cad_worker_main.cpp)
target_link_libraries(pipeslam-cad-worker PRIVATE pipeslam_cad_worker pipeslam_warnings)

add_library(pipeslam_app
  cli_args.cpp
  progress_bar.cpp
  worlds_command.cpp
  simulate_command.cpp
  replay_command.cpp
  bench_command.cpp
  eval_command.cpp
  run_command.cpp
  snapshot_command.cpp
  render_command.cpp
  serve_command.cpp
  import_command.cpp
)
target_include_directories(pipeslam_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pipeslam_app
  PUBLIC pipeslam_mission pipeslam_cad_worker pipeslam_web pipeslam_render pipeslam_sim pipeslam_engine nlohmann_json::nlohmann_json
  PRIVATE pipeslam_warnings)

add_executable(pipeslam main.cpp)
target_link_libraries(pipeslam PRIVATE pipeslam_app pipeslam_warnings)
add_dependencies(pipeslam pipeslam-cad-worker)
