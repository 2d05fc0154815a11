# SPDX-License-Identifier: GPL-3.0-or-later
set(FLUXCAL_SOURCES
  calibrate.c
  calibrate_ekf.c
  calibrate_accel.c
  calibrate_gyro.c
  calibrate_against.c
  calibrate_lag.c
  calibrate_nine.c
  calibrate_stages.c
  calibration.c
  coverage.c
  ekf.c
  figures.c
  fit.c
  fit_kernels.c
  fit_lm.c
  fit_start.c
  layout.c
  jackknife.c
  outliers.c
  geomag.c
  linalg.c
  median.c
  models.c
  thermal.c
  model.c
  observability.c
  reference.c
  screen.c
  sim.c
  status.c
  vector.c
  version.c
  workspace.c)

set(FLUXCAL_PUBLIC_HEADERS
  ${PROJECT_SOURCE_DIR}/include/fluxcal/fluxcal.h
  ${PROJECT_SOURCE_DIR}/include/fluxcal/export.h
  ${PROJECT_SOURCE_DIR}/include/fluxcal/version.h
  ${PROJECT_SOURCE_DIR}/include/fluxcal/status.h
  ${PROJECT_SOURCE_DIR}/include/fluxcal/workspace.h
  ${PROJECT_SOURCE_DIR}/include/fluxcal/model.h
  ${PROJECT_SOURCE_DIR}/include/fluxcal/coverage.h
  ${PROJECT_SOURCE_DIR}/include/fluxcal/ekf.h
  ${PROJECT_SOURCE_DIR}/include/fluxcal/fit.h
  ${PROJECT_SOURCE_DIR}/include/fluxcal/calibration.h
  ${PROJECT_SOURCE_DIR}/include/fluxcal/calibrate.h
  ${PROJECT_SOURCE_DIR}/include/fluxcal/sim.h
  ${PROJECT_SOURCE_DIR}/include/fluxcal/geomag.h
  ${PROJECT_SOURCE_DIR}/include/fluxcal/reference.h
  ${PROJECT_SOURCE_DIR}/include/fluxcal/vector.h
  ${PROJECT_SOURCE_DIR}/include/fluxcal/thermal.h
  ${PROJECT_SOURCE_DIR}/include/fluxcal/layout.h)
# C++17 over the C libraries, installed with the core's headers; it takes in
# file.h and device.h when they are installed beside it.
set(FLUXCAL_CXX_HEADER ${PROJECT_SOURCE_DIR}/include/fluxcal/fluxcal.hpp)
set(FLUXCAL_PUBLIC_HEADERS ${FLUXCAL_PUBLIC_HEADERS} PARENT_SCOPE)

# IGRF-14's coefficients: IAGA's file, carried as data, becomes a C table.
set(FLUXCAL_IGRF_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data/igrf14.shc)
set(FLUXCAL_IGRF_TABLE ${CMAKE_CURRENT_BINARY_DIR}/igrf_table.c)
set(FLUXCAL_IGRF_TABLE ${FLUXCAL_IGRF_TABLE} PARENT_SCOPE)
add_custom_command(OUTPUT ${FLUXCAL_IGRF_TABLE}
  COMMAND ${CMAKE_COMMAND} -DINPUT=${FLUXCAL_IGRF_DATA} -DOUTPUT=${FLUXCAL_IGRF_TABLE}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/igrf_table.cmake
  DEPENDS ${FLUXCAL_IGRF_DATA} ${CMAKE_CURRENT_SOURCE_DIR}/igrf_table.cmake
  COMMENT "IGRF-14 coefficients from data/igrf14.shc"
  VERBATIM)

# Compiled once, linked into both libraries.
add_library(fluxcal_objects OBJECT ${FLUXCAL_SOURCES} ${FLUXCAL_IGRF_TABLE})
set_target_properties(fluxcal_objects PROPERTIES
  POSITION_INDEPENDENT_CODE ON
  C_VISIBILITY_PRESET hidden)
target_compile_definitions(fluxcal_objects PRIVATE FLUXCAL_BUILDING_LIBRARY)
if(FLUXCAL_PORTABLE)
  target_compile_definitions(fluxcal_objects PRIVATE FLUXCAL_PORTABLE)
endif()
# The core never reads errno, and a sqrt() that may set it cannot be turned
# into vector arithmetic: every pass of the batch fit takes one per reading.
# The results are the same to the bit (sqrt is correctly rounded either way).
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(fluxcal_objects PRIVATE -fno-math-errno)
endif()
target_include_directories(fluxcal_objects PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>)
target_include_directories(fluxcal_objects PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fluxcal_objects PUBLIC GSL::gsl)

set(FLUXCAL_VERSION_SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/libfluxcal.map)
add_library(fluxcal SHARED $<TARGET_OBJECTS:fluxcal_objects>)
set_target_properties(fluxcal PROPERTIES
  VERSION ${FLUXCAL_ABI_VERSION}
  SOVERSION ${FLUXCAL_SOVERSION}
  LINK_DEPENDS ${FLUXCAL_VERSION_SCRIPT})
target_link_options(fluxcal PRIVATE
  "LINKER:--version-script=${FLUXCAL_VERSION_SCRIPT}" "LINKER:--no-undefined")
target_include_directories(fluxcal PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
if(FLUXCAL_GSL_STATIC)
  # Debian's libgsl.a and libgslcblas.a are position-independent; the version
  # script keeps every GSL symbol local to libfluxcal.
  find_library(FLUXCAL_GSL_ARCHIVE NAMES libgsl.a REQUIRED)
  find_library(FLUXCAL_GSLCBLAS_ARCHIVE NAMES libgslcblas.a REQUIRED)
  target_sources(fluxcal PRIVATE cblas_xerbla.c)
  set_source_files_properties(cblas_xerbla.c PROPERTIES COMPILE_OPTIONS "-fvisibility=hidden")
  target_link_libraries(fluxcal PRIVATE ${FLUXCAL_GSL_ARCHIVE} ${FLUXCAL_GSLCBLAS_ARCHIVE} m)
else()
  target_link_libraries(fluxcal PRIVATE GSL::gsl m)
endif()

add_library(fluxcal_static STATIC $<TARGET_OBJECTS:fluxcal_objects>)
set_target_properties(fluxcal_static PROPERTIES OUTPUT_NAME fluxcal EXPORT_NAME fluxcal_static)
target_include_directories(fluxcal_static PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_definitions(fluxcal_static INTERFACE FLUXCAL_STATIC_DEFINE)
target_link_libraries(fluxcal_static PUBLIC GSL::gsl m)

add_library(fluxcal::fluxcal ALIAS fluxcal)
add_library(fluxcal::fluxcal_static ALIAS fluxcal_static)

if(FLUXCAL_PYTHON_PACKAGE)
  # One file, named by the SONAME, where the package's loader looks (a wheel
  # cannot hold the usual symbolic links).
  install(FILES $<TARGET_FILE:fluxcal> DESTINATION fluxcal/_lib
    RENAME libfluxcal.so.${FLUXCAL_SOVERSION})
  return()
endif()

# Install: headers, both libraries, pkg-config file and a CMake package.
include(CMakePackageConfigHelpers)
install(FILES ${FLUXCAL_PUBLIC_HEADERS} ${FLUXCAL_CXX_HEADER}
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/fluxcal)
install(TARGETS fluxcal fluxcal_static EXPORT fluxcalTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
set(FLUXCAL_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/fluxcal)
install(EXPORT fluxcalTargets NAMESPACE fluxcal:: DESTINATION ${FLUXCAL_CMAKE_DIR})
configure_package_config_file(fluxcalConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/fluxcalConfig.cmake
  INSTALL_DESTINATION ${FLUXCAL_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/fluxcalConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/fluxcalConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/fluxcalConfigVersion.cmake
  DESTINATION ${FLUXCAL_CMAKE_DIR})
# Relative to the .pc file, so an installed tree can be moved.
file(RELATIVE_PATH FLUXCAL_PC_TO_PREFIX
  ${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig ${CMAKE_INSTALL_PREFIX})
configure_file(fluxcal.pc.in ${CMAKE_CURRENT_BINARY_DIR}/fluxcal.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/fluxcal.pc
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
