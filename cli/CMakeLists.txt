# SPDX-License-Identifier: GPL-3.0-or-later
# fluxcal-cli links the public APIs of libfluxcal and libfluxcal-device only
# (the shared libraries, whose other symbols are hidden). Everything but main.c is a static library so
# the tests can reach the parsers and writers directly.
find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson>=2.10)

add_library(fluxcal_cli_internal STATIC
  cli.c
  report.c
  cmd_acquire.c
  cmd_fit.c
  cmd_apply.c
  cmd_export.c
  cmd_devices.c
  field.c)
target_include_directories(fluxcal_cli_internal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  ${PROJECT_SOURCE_DIR}/common)
# POSIX for mkstemp, fsync, sigaction, clock_gettime, isatty.
target_compile_definitions(fluxcal_cli_internal PUBLIC _POSIX_C_SOURCE=200809L)
target_link_libraries(fluxcal_cli_internal PUBLIC fluxcal fluxcal-file fluxcal-device fluxcal_text
  PkgConfig::JANSSON m)
set_target_properties(fluxcal_cli_internal PROPERTIES CXX_STANDARD 11 CXX_EXTENSIONS OFF)

add_executable(fluxcal-cli main.c)
target_link_libraries(fluxcal-cli PRIVATE fluxcal_cli_internal)
install(TARGETS fluxcal-cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
