# SPDX-License-Identifier: GPL-3.0-or-later
# libfluxcal-file: the calibration file, the exports and the words every
# front end shows, beside the core so that the core stays free of JSON,
# files and allocation. The same ABI rules as libfluxcal: one export macro,
# hidden visibility, a version script, its own SOVERSION and an abidiff
# baseline (abi/libfluxcal-file.abi).
find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson>=2.10)

set(FLUXCAL_FILE_SOVERSION 1)
set(FLUXCAL_FILE_ABI_VERSION 1.4.0)
set(FLUXCAL_FILE_PUBLIC_HEADERS
  ${PROJECT_SOURCE_DIR}/include/fluxcal/file.h
  ${PROJECT_SOURCE_DIR}/include/fluxcal/file_export.h)
set(FLUXCAL_FILE_PUBLIC_HEADERS ${FLUXCAL_FILE_PUBLIC_HEADERS} PARENT_SCOPE)

set(FLUXCAL_FILE_MAP ${CMAKE_CURRENT_SOURCE_DIR}/libfluxcal-file.map)
add_library(fluxcal-file SHARED
  calfile_read.c calfile_write.c export.c layout.c publish.c version.c words.c)
set_target_properties(fluxcal-file PROPERTIES
  VERSION ${FLUXCAL_FILE_ABI_VERSION}
  SOVERSION ${FLUXCAL_FILE_SOVERSION}
  C_VISIBILITY_PRESET hidden
  # common/'s numbers are C++ built without exceptions: nothing of the C++
  # runtime is needed, so the library links as C
  LINKER_LANGUAGE C
  LINK_DEPENDS ${FLUXCAL_FILE_MAP})
target_link_options(fluxcal-file PRIVATE
  "LINKER:--version-script=${FLUXCAL_FILE_MAP}" "LINKER:--no-undefined" "LINKER:--as-needed")
target_compile_definitions(fluxcal-file PRIVATE _POSIX_C_SOURCE=200809L)
target_include_directories(fluxcal-file PRIVATE ${PROJECT_SOURCE_DIR}/common)
target_include_directories(fluxcal-file PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(fluxcal-file PUBLIC fluxcal PRIVATE fluxcal_text PkgConfig::JANSSON m)
set_target_properties(fluxcal-file PROPERTIES EXPORT_NAME file)
add_library(fluxcal::file ALIAS fluxcal-file)

if(FLUXCAL_PYTHON_PACKAGE)
  # Beside libfluxcal.so.1 in the package, where it finds it ($ORIGIN).
  set_target_properties(fluxcal-file PROPERTIES INSTALL_RPATH "$ORIGIN" BUILD_WITH_INSTALL_RPATH ON)
  install(FILES $<TARGET_FILE:fluxcal-file> DESTINATION fluxcal/_lib
    RENAME libfluxcal-file.so.${FLUXCAL_FILE_SOVERSION})
  return()
endif()

install(FILES ${FLUXCAL_FILE_PUBLIC_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/fluxcal)
install(TARGETS fluxcal-file EXPORT fluxcalTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
file(RELATIVE_PATH FLUXCAL_PC_TO_PREFIX
  ${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig ${CMAKE_INSTALL_PREFIX})
configure_file(fluxcal-file.pc.in ${CMAKE_CURRENT_BINARY_DIR}/fluxcal-file.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/fluxcal-file.pc
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
