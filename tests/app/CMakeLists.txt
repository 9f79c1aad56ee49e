pipeslam_test(cli_test cli_test.cpp pipeslam_app)
target_compile_definitions(cli_test PRIVATE PIPESLAM_BINARY="$<TARGET_FILE:pipeslam>")
add_dependencies(cli_test pipeslam)
pipeslam_test(mapping_geometry_test mapping_geometry_test.cpp pipeslam_app)
