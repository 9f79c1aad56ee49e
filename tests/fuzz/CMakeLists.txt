# libFuzzer targets, built on their own with clang (not part of the main build: libFuzzer needs
# clang, and the sanitizers would slow every test). input_fuzzer (world files, TUM, recordings, GLB tiles:
# our own parsers) and cad_worker_fuzzer (CAD models through the isolated importer, as the
# server reads them) run for a bounded time in `./setup.sh test` (run_fuzzers.sh);
# cad_import_fuzzer feeds assimp in-process, where assimp's own crashes are findings for the
# isolated importer, not CI failures:
#   cmake -S tests/fuzz -B build/fuzz -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo
#   cmake --build build/fuzz -j2
#   ASAN_OPTIONS=detect_leaks=0 build/fuzz/cad_import_fuzzer -max_total_time=150 -timeout=20 \
#       build/fuzz/corpus tests/fuzz/seeds
# (leak detection off: assimp 5.2 leaks a few KB on some malformed PLY files, not ours to fix)
cmake_minimum_required(VERSION 3.22)
project(pipeslam_fuzz CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(embree 3 REQUIRED)
find_package(assimp REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(ZLIB REQUIRED)
set(SIM ${CMAKE_CURRENT_SOURCE_DIR}/../../sim)
add_executable(cad_import_fuzzer cad_import_fuzzer.cpp
  ${SIM}/cad/cad_mesh.cpp ${SIM}/cad/network_extraction.cpp
  ${SIM}/geometry/ray_caster.cpp ${CMAKE_CURRENT_SOURCE_DIR}/../../engine/core/triangle_mesh.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/../../engine/io/ply_header.cpp)
target_include_directories(cad_import_fuzzer PRIVATE ${SIM} ${CMAKE_CURRENT_SOURCE_DIR}/../../engine)
target_compile_options(cad_import_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
target_link_options(cad_import_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(cad_import_fuzzer PRIVATE Eigen3::Eigen embree assimp::assimp)

set(ENGINE ${CMAKE_CURRENT_SOURCE_DIR}/../../engine)
add_executable(input_fuzzer input_fuzzer.cpp
  ${SIM}/world/world.cpp ${SIM}/world/world_loader.cpp ${SIM}/world/network_validation.cpp ${SIM}/sensors/noise_presets.cpp
  ${SIM}/geometry/junction_cut.cpp
  ${ENGINE}/eval/tum_io.cpp ${ENGINE}/core/atomic_file.cpp ${ENGINE}/core/types.cpp ${ENGINE}/io/recording.cpp
  ${ENGINE}/io/recording_blocks.cpp ${ENGINE}/io/glb_reader.cpp)
target_include_directories(input_fuzzer PRIVATE ${SIM} ${ENGINE})
target_compile_definitions(input_fuzzer PRIVATE PIPESLAM_SOURCE_ASSETS="${CMAKE_CURRENT_SOURCE_DIR}/../../assets")
target_compile_options(input_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
target_link_options(input_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
target_link_libraries(input_fuzzer PRIVATE Eigen3::Eigen yaml-cpp ZLIB::ZLIB PkgConfig::ZSTD)

# CAD models through the isolated importer: the child is the release build's pipeslam-cad-worker
# (PIPESLAM_CAD_WORKER), this side (decoding its answer, the network extraction) is sanitized.
set(APP ${CMAKE_CURRENT_SOURCE_DIR}/../../app)
add_executable(cad_worker_fuzzer cad_worker_fuzzer.cpp ${APP}/cad_worker.cpp ${ENGINE}/core/atomic_file.cpp
  ${SIM}/cad/cad_mesh.cpp ${SIM}/cad/network_extraction.cpp
  ${SIM}/geometry/ray_caster.cpp ${CMAKE_CURRENT_SOURCE_DIR}/../../engine/core/triangle_mesh.cpp
  ${ENGINE}/io/ply_header.cpp)
target_include_directories(cad_worker_fuzzer PRIVATE ${SIM} ${ENGINE} ${APP})
target_compile_options(cad_worker_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
target_link_options(cad_worker_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(cad_worker_fuzzer PRIVATE Eigen3::Eigen embree assimp::assimp)
