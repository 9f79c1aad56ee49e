find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB_CLIENT REQUIRED IMPORTED_TARGET cpp-httplib)

pipeslam_test(server_test server_test.cpp pipeslam_web PkgConfig::HTTPLIB_CLIENT)
