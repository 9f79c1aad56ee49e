# web: the embedded HTTP server (cpp-httplib), the run index (SQLite) and the background runs.
# The browser UI lives in web/ui (plain ES modules, three.js from npm).
find_package(PkgConfig REQUIRED)
# Debian's cpp-httplib is a compiled library; its pkg-config flags carry the OpenSSL, zlib and
# brotli defines the library was built with (see PLATFORM-NOTES).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(SQLite3 REQUIRED)

add_library(pipeslam_web
  json_schema.cpp
  report_sections.cpp
  run_store.cpp
  run_manager.cpp
  server.cpp
)
target_include_directories(pipeslam_web PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pipeslam_web
  PUBLIC pipeslam_engine nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE PkgConfig::HTTPLIB SQLite::SQLite3 pipeslam_warnings)
target_compile_definitions(pipeslam_web PUBLIC PIPESLAM_WEB_DIR="${CMAKE_CURRENT_SOURCE_DIR}/ui")
