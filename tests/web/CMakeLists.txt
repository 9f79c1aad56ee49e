find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB_CLIENT REQUIRED IMPORTED_TARGET cpp-httplib)

pipeslam_test(server_test server_test.cpp pipeslam_web PkgConfig::HTTPLIB_CLIENT)

# The UI in Debian's chromium (playwright-core from web/ui/node_modules; setup.sh runs npm ci).
find_program(NODE_EXECUTABLE node REQUIRED)
add_test(NAME Web.BrowserPlanLiveReviewAnnotate
         COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/ui_test.mjs $<TARGET_FILE:pipeslam>
                 ${PROJECT_BINARY_DIR}/test-artifacts/web)
set_tests_properties(Web.BrowserPlanLiveReviewAnnotate PROPERTIES TIMEOUT 900 ENVIRONMENT "DISPLAY=")
