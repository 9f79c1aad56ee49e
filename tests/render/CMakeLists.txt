find_package(assimp REQUIRED)

pipeslam_test(views_test views_test.cpp pipeslam_render)
target_include_directories(views_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(views_test PRIVATE
  PIPESLAM_ARTIFACTS_DIR="${PROJECT_BINARY_DIR}/test-artifacts/render")
pipeslam_test(label_layout_test label_layout_test.cpp pipeslam_render)
target_include_directories(label_layout_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
pipeslam_test(mesh_tiles_test mesh_tiles_test.cpp pipeslam_render assimp::assimp nlohmann_json::nlohmann_json)
target_include_directories(mesh_tiles_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

# Goldens are rewritten only on purpose, never by a test run.
add_custom_target(update-goldens
  COMMAND ${CMAKE_COMMAND} -E env PIPESLAM_UPDATE_GOLDENS=1 $<TARGET_FILE:views_test>
  DEPENDS views_test
  COMMENT "Rewriting tests/render/golden/*.png from the current renderer"
  VERBATIM)

pipeslam_test(live_frames_test live_frames_test.cpp pipeslam_render nlohmann_json::nlohmann_json)
target_include_directories(live_frames_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
