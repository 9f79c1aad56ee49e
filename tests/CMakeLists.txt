find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per unit test file, discovered by CTest.
function(pipeslam_test name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE GTest::gtest_main pipeslam_warnings ${ARGN})
  target_compile_definitions(${name} PRIVATE
    PIPESLAM_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
    PIPESLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

add_subdirectory(engine)
add_subdirectory(sim)
add_subdirectory(render)
add_subdirectory(web)
add_subdirectory(mission)
add_subdirectory(app)

# The source folders' layering from their includes (app -> mission -> web, render, sim -> engine).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME Layers.EveryIncludeStaysInItsFolderOrGoesDown
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/layers/check_layers.py)
