cmake_minimum_required(VERSION 3.22)
# C is required: VTK's and PCL's CMake configs look for MPI::MPI_C (see PLATFORM-NOTES).
project(pipeslam VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(PIPESLAM_WERROR "Treat warnings as errors" OFF)
option(PIPESLAM_BUILD_TESTS "Build the GoogleTest suite" ON)

add_library(pipeslam_warnings INTERFACE)
target_compile_options(pipeslam_warnings INTERFACE -Wall -Wextra -Wpedantic
                       $<$<BOOL:${PIPESLAM_WERROR}>:-Werror>)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(embree 3 REQUIRED)
find_package(Ceres 2.1 REQUIRED)
find_package(Threads REQUIRED)

# Dependency direction: app -> web -> render -> engine; app -> sim -> engine.
add_subdirectory(engine)
add_subdirectory(sim)
add_subdirectory(render)
add_subdirectory(web)
add_subdirectory(mission)
add_subdirectory(app)

if(PIPESLAM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
