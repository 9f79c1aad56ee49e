# The CAD importer's libFuzzer target, built on its own with clang (not part of the main build:
# libFuzzer needs clang and the sanitizers would slow every test):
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
set(SIM ${CMAKE_CURRENT_SOURCE_DIR}/../../sim)
add_executable(cad_import_fuzzer cad_import_fuzzer.cpp
  ${SIM}/cad/cad_mesh.cpp ${SIM}/cad/network_extraction.cpp
  ${SIM}/geometry/ray_caster.cpp ${SIM}/geometry/triangle_mesh.cpp)
target_include_directories(cad_import_fuzzer PRIVATE ${SIM} ${CMAKE_CURRENT_SOURCE_DIR}/../../engine)
target_compile_options(cad_import_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
target_link_options(cad_import_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(cad_import_fuzzer PRIVATE Eigen3::Eigen embree assimp::assimp)
