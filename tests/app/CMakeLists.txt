pipeslam_test(cli_test cli_test.cpp pipeslam_app)
target_compile_definitions(cli_test PRIVATE PIPESLAM_BINARY="$<TARGET_FILE:pipeslam>")
add_dependencies(cli_test pipeslam)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB_APP_CLIENT REQUIRED IMPORTED_TARGET cpp-httplib)
pipeslam_test(serve_import_test serve_import_test.cpp pipeslam_app PkgConfig::HTTPLIB_APP_CLIENT)
# The server's imports through the dedicated worker; the fuzz corpus through pipeslam itself
# (the fallback when the worker is not installed beside it).
target_compile_definitions(serve_import_test PRIVATE PIPESLAM_CAD_WORKER="$<TARGET_FILE:pipeslam-cad-worker>")
add_dependencies(serve_import_test pipeslam-cad-worker)
pipeslam_test(fuzz_corpus_test fuzz_corpus_test.cpp pipeslam_app PkgConfig::HTTPLIB_APP_CLIENT)
target_compile_definitions(fuzz_corpus_test PRIVATE PIPESLAM_BINARY="$<TARGET_FILE:pipeslam>"
                           PIPESLAM_FUZZ_CORPUS="${CMAKE_SOURCE_DIR}/tests/fuzz/corpus")
add_dependencies(fuzz_corpus_test pipeslam)
