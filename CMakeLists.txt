# SPDX-License-Identifier: GPL-3.0-or-later
cmake_minimum_required(VERSION 3.18)

# The project version lives in one place, include/fluxcal/version.h.
file(STRINGS include/fluxcal/version.h _fluxcal_version_lines
     REGEX "^#define FLUXCAL_VERSION_(MAJOR|MINOR|PATCH) [0-9]+$")
foreach(_line IN LISTS _fluxcal_version_lines)
  string(REGEX REPLACE "^#define FLUXCAL_VERSION_([A-Z]+) ([0-9]+)$" "\\1;\\2" _pair "${_line}")
  list(GET _pair 0 _part)
  list(GET _pair 1 _value)
  set(FLUXCAL_VERSION_${_part} ${_value})
endforeach()

project(fluxcal
  VERSION ${FLUXCAL_VERSION_MAJOR}.${FLUXCAL_VERSION_MINOR}.${FLUXCAL_VERSION_PATCH}
  DESCRIPTION "Calibration of three-axis fluxgate magnetometers"
  LANGUAGES C)

# The ABI version is not the project version: SOVERSION changes only on an
# incompatible change; the minor number counts added interfaces (one node
# each in lib/libfluxcal.map).
set(FLUXCAL_SOVERSION 1)
set(FLUXCAL_ABI_VERSION 1.9.0)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  # Debug information is kept so libabigail can read the ABI.
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(FLUXCAL_BUILD_CLI "Build fluxcal-cli (needs jansson)" ON)
option(FLUXCAL_BUILD_TESTS "Build the test suite" ON)
option(FLUXCAL_BUILD_BENCH "Build the benchmarks" ON)
option(FLUXCAL_BUILD_EXAMPLES "Build the examples" ON)
option(FLUXCAL_PORTABLE
  "Only portable C in the core: no AVX kernels for the batch fit, chosen at run time on x86" OFF)
set(FLUXCAL_SANITIZE "" CACHE STRING "Sanitizers for every target, e.g. address,undefined")
option(FLUXCAL_GSL_STATIC
  "Link GSL into libfluxcal.so itself (a library that needs nothing but libc and libm)" OFF)
option(FLUXCAL_PYTHON_PACKAGE
  "Install only libfluxcal.so.1, into the Python package's fluxcal/_lib (bindings/python/pyproject.toml)"
  OFF)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
add_compile_options(-Wall -Wextra -pedantic)
# Warnings stop the build in CI (scripts/test.sh turns this on), not in a
# user's or a packager's build, whose compiler may know warnings ours does not.
option(FLUXCAL_WERROR "Treat compiler warnings as errors" OFF)
if(FLUXCAL_WERROR)
  add_compile_options(-Werror)
endif()
if(FLUXCAL_SANITIZE)
  add_compile_options(-fsanitize=${FLUXCAL_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${FLUXCAL_SANITIZE})
endif()

include(GNUInstallDirs)
find_package(GSL 2.5 REQUIRED)

add_subdirectory(lib)
option(FLUXCAL_BUILD_DEVICE "Build libfluxcal-device (needs libusb and hidapi)" ON)
option(FLUXCAL_BUILD_FILE "Build libfluxcal-file (needs jansson)" ON)
if(FLUXCAL_BUILD_CLI AND NOT FLUXCAL_BUILD_FILE)
  message(FATAL_ERROR "fluxcal-cli needs libfluxcal-file: FLUXCAL_BUILD_FILE=ON")
endif()
if(FLUXCAL_BUILD_DEVICE OR FLUXCAL_BUILD_CLI OR FLUXCAL_BUILD_FILE)
  # common/'s correctly rounded conversions are C++ (Dragonbox, fast_float);
  # enabled here, where file/, device/ and cli/ see it.
  enable_language(CXX)
  # here, for the fuzzers and the ThreadSanitizer test too, which compile
  # common/ on their own with FLUXCAL_NUMBER_INCLUDES
  find_package(dragonbox 1.1 REQUIRED)
  find_package(FastFloat REQUIRED)
  set(FLUXCAL_NUMBER_INCLUDES)
  foreach(_package dragonbox::dragonbox FastFloat::fast_float)
    get_target_property(_dirs ${_package} INTERFACE_INCLUDE_DIRECTORIES)
    foreach(_include ${_dirs})
      list(APPEND FLUXCAL_NUMBER_INCLUDES -I${_include})
    endforeach()
  endforeach()
  add_subdirectory(common)
endif()
if(FLUXCAL_BUILD_FILE)
  add_subdirectory(file)
endif()
if(FLUXCAL_BUILD_DEVICE)
  add_subdirectory(device)
endif()
if(FLUXCAL_BUILD_CLI)
  add_subdirectory(cli)
endif()
if(FLUXCAL_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(FLUXCAL_BUILD_BENCH OR FLUXCAL_BUILD_TESTS)
  add_subdirectory(tests/scenario)
endif()
if(FLUXCAL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(FLUXCAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  add_subdirectory(bindings/python)
  if(TARGET fluxcal-device)
    add_subdirectory(fuzz)
  endif()
endif()
