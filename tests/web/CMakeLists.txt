find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB_CLIENT REQUIRED IMPORTED_TARGET cpp-httplib)

pipeslam_test(server_test server_test.cpp pipeslam_web PkgConfig::HTTPLIB_CLIENT)
pipeslam_test(json_schema_test json_schema_test.cpp pipeslam_web)

# The UI in Debian's chromium (playwright-core from web/ui/node_modules; setup.sh runs npm ci).
find_program(NODE_EXECUTABLE node REQUIRED)
add_test(NAME Web.BrowserPlanLiveReviewAnnotate
         COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/ui_test.mjs $<TARGET_FILE:pipeslam>
                 ${PROJECT_BINARY_DIR}/test-artifacts/web)
set_tests_properties(Web.BrowserPlanLiveReviewAnnotate PROPERTIES TIMEOUT 900 ENVIRONMENT "DISPLAY=")

# The review at kunming's scale: a run without LiDAR (minutes, not the quarter hour of a LiDAR
# run; its 1.2 GB recording deleted, the review does not read it) given a synthetic map, then
# the browser over it.
add_executable(long_review_fixture long_review_fixture.cpp)
target_link_libraries(long_review_fixture PRIVATE pipeslam_mission pipeslam_warnings)
set(PIPESLAM_LONG_RUNS ${PROJECT_BINARY_DIR}/test-fixtures/long-review)
add_test(NAME Web.LongReviewFixture
         COMMAND sh -c "\"$0\" run --world kunming --seed 1 --no-lidar --no-images --quiet --force --out \"$2\" >/dev/null && rm -rf \"$2/recording\" && \"$1\" \"$2\" && \"$0\" render \"$2\" >/dev/null"
                 $<TARGET_FILE:pipeslam> $<TARGET_FILE:long_review_fixture> ${PIPESLAM_LONG_RUNS}/kunming-seed1)
set_tests_properties(Web.LongReviewFixture PROPERTIES FIXTURES_SETUP long_review TIMEOUT 1800)
add_test(NAME Web.BrowserReviewsTheKunmingNetwork
         COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/ui_long_test.mjs $<TARGET_FILE:pipeslam>
                 ${PIPESLAM_LONG_RUNS} kunming-seed1 ${PROJECT_BINARY_DIR}/test-artifacts/web-long)
set_tests_properties(Web.BrowserReviewsTheKunmingNetwork PROPERTIES FIXTURES_REQUIRED long_review TIMEOUT 900 ENVIRONMENT "DISPLAY=")
# The tiles of that kunming-scale run through the Khronos glTF validator.
add_test(NAME Web.TilesPassTheGltfValidator
         COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/validate_tiles.mjs ${PIPESLAM_LONG_RUNS}/kunming-seed1)
set_tests_properties(Web.TilesPassTheGltfValidator PROPERTIES FIXTURES_REQUIRED long_review TIMEOUT 600)
