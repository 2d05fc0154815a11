# SPDX-License-Identifier: GPL-3.0-or-later
find_package(PkgConfig REQUIRED)
# Debian's cmocka 1.1.5 ships no CMake target; pkg-config it is.
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)

# One cmocka executable per area, each a ctest test.
foreach(area api model fit ekf observability sim paper noalloc)
  add_executable(test_${area} test_${area}.c)
  target_link_libraries(test_${area} PRIVATE fluxcal PkgConfig::CMOCKA m)
  add_test(NAME ${area} COMMAND test_${area})
endforeach()
target_link_libraries(test_noalloc PRIVATE GSL::gsl)
