# SPDX-License-Identifier: GPL-3.0-or-later
find_package(PkgConfig REQUIRED)
# Debian's cmocka 1.1.5 ships no CMake target; pkg-config it is.
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)

# One cmocka executable per area, each a ctest test.
set(FLUXCAL_TEST_AREAS api model fit calibrate calibration outliers ekf observability sim paper realdata
  screen models
  geomag vector thermal attitude gyro)
if(NOT FLUXCAL_SANITIZE)
  # It replaces malloc for the whole process, which the sanitizers own.
  list(APPEND FLUXCAL_TEST_AREAS noalloc)
endif()
foreach(area ${FLUXCAL_TEST_AREAS})
  add_executable(test_${area} test_${area}.c)
  target_link_libraries(test_${area} PRIVATE fluxcal PkgConfig::CMOCKA m)
  add_test(NAME ${area} COMMAND test_${area})
endforeach()
target_link_libraries(test_ekf PRIVATE fluxcal_scenarios)
target_link_libraries(test_outliers PRIVATE fluxcal_scenarios)
target_link_libraries(test_calibrate PRIVATE fluxcal_scenarios)
target_link_libraries(test_calibration PRIVATE fluxcal_scenarios)
target_link_libraries(test_vector PRIVATE fluxcal_scenarios)
target_link_libraries(test_attitude PRIVATE fluxcal_scenarios)
target_link_libraries(test_gyro PRIVATE fluxcal_scenarios)
target_link_libraries(test_thermal PRIVATE fluxcal_scenarios)
# A hang (the observability test's degenerate numbers) fails, not stalls.
set_tests_properties(observability PROPERTIES TIMEOUT 60)
# A user's clone has no ../shared; the test skips then.
target_compile_definitions(test_realdata PRIVATE
  FLUXCAL_REALDATA_DIR="${PROJECT_SOURCE_DIR}/../shared/realdata")
target_compile_definitions(test_geomag PRIVATE
  FLUXCAL_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
if(TARGET test_noalloc)
  target_link_libraries(test_noalloc PRIVATE GSL::gsl)
endif()

# Every public header compiles alone, as C99 and as C++, with all warnings.
set(_headertest_dir ${CMAKE_CURRENT_BINARY_DIR}/headertest)
set(_headertest_c "")
set(_headertest_cxx "")
foreach(header ${FLUXCAL_PUBLIC_HEADERS} ${FLUXCAL_DEVICE_PUBLIC_HEADERS}
    ${FLUXCAL_FILE_PUBLIC_HEADERS})
  get_filename_component(name ${header} NAME_WE)
  file(WRITE ${_headertest_dir}/${name}.c "#include <fluxcal/${name}.h>\nint headertest_${name}_c;\n")
  file(WRITE ${_headertest_dir}/${name}.cpp "#include <fluxcal/${name}.h>\nint headertest_${name}_cxx;\n")
  list(APPEND _headertest_c ${_headertest_dir}/${name}.c)
  list(APPEND _headertest_cxx ${_headertest_dir}/${name}.cpp)
endforeach()
add_library(headertest_c OBJECT ${_headertest_c})
target_include_directories(headertest_c PRIVATE ${PROJECT_SOURCE_DIR}/include)
include(CheckLanguage)
check_language(CXX)
if(CMAKE_CXX_COMPILER)
  enable_language(CXX)
  add_library(headertest_cxx OBJECT ${_headertest_cxx})
  set_target_properties(headertest_cxx PROPERTIES CXX_STANDARD 11 CXX_EXTENSIONS OFF)
  target_include_directories(headertest_cxx PRIVATE ${PROJECT_SOURCE_DIR}/include)
else()
  message(WARNING "no C++ compiler: the C++ header test is not built")
endif()

add_test(NAME exports COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_exports.sh
  $<TARGET_FILE:fluxcal> ${PROJECT_SOURCE_DIR}/abi/libfluxcal.symbols)
if(TARGET fluxcal-device)
  add_executable(test_device test_device.c)
  target_compile_definitions(test_device PRIVATE _DEFAULT_SOURCE)
  target_link_libraries(test_device PRIVATE fluxcal_device_decoders PkgConfig::CMOCKA m)
  add_test(NAME device COMMAND test_device)
  add_executable(test_device_columns test_device_columns.c)
  target_compile_definitions(test_device_columns PRIVATE _DEFAULT_SOURCE)
  target_link_libraries(test_device_columns PRIVATE fluxcal-device fluxcal PkgConfig::CMOCKA m)
  add_test(NAME device-columns COMMAND test_device_columns)
  add_test(NAME exports-device COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_exports.sh
    $<TARGET_FILE:fluxcal-device> ${PROJECT_SOURCE_DIR}/abi/libfluxcal-device.symbols)
  if(NOT FLUXCAL_SANITIZE)
    add_test(NAME abi-device COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_abi.sh
      $<TARGET_FILE:fluxcal-device> ${PROJECT_SOURCE_DIR}/abi/libfluxcal-device.abi)
    set_tests_properties(abi-device PROPERTIES SKIP_RETURN_CODE 77)
  endif()
endif()
# libfluxcal-file: the calibration file, exports, words, publishing.
if(TARGET fluxcal-file)
  add_executable(test_file test_file.c)
  # (_GNU_SOURCE: dlvsym, for the older programs' versions of read and load)
  target_compile_definitions(test_file PRIVATE _GNU_SOURCE
    FLUXCAL_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  target_link_libraries(test_file PRIVATE fluxcal-file fluxcal fluxcal_scenarios
    PkgConfig::CMOCKA m ${CMAKE_DL_LIBS})
  add_test(NAME file COMMAND test_file)
  if(TARGET fluxcal-device AND CMAKE_CXX_COMPILER)
    # the C++ header over all three libraries
    add_executable(test_cpp test_cpp.cpp)
    set_target_properties(test_cpp PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON
      CXX_EXTENSIONS OFF)
    target_compile_definitions(test_cpp PRIVATE _POSIX_C_SOURCE=200809L
      FLUXCAL_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
    target_link_libraries(test_cpp PRIVATE fluxcal-file fluxcal-device fluxcal PkgConfig::CMOCKA)
    add_test(NAME cpp COMMAND test_cpp)
  endif()
  add_test(NAME exports-file COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_exports.sh
    $<TARGET_FILE:fluxcal-file> ${PROJECT_SOURCE_DIR}/abi/libfluxcal-file.symbols)
  if(NOT FLUXCAL_SANITIZE)
    add_test(NAME abi-file COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_abi.sh
      $<TARGET_FILE:fluxcal-file> ${PROJECT_SOURCE_DIR}/abi/libfluxcal-file.abi)
    set_tests_properties(abi-file PROPERTIES SKIP_RETURN_CODE 77)
  endif()
endif()
add_test(NAME core_objects COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_core_objects.sh
  $<TARGET_FILE:fluxcal_static>)
if(NOT FLUXCAL_SANITIZE)
  # The baseline describes a plain build; instrumented code differs by design.
  add_test(NAME abi COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_abi.sh
    $<TARGET_FILE:fluxcal> ${PROJECT_SOURCE_DIR}/abi/libfluxcal.abi)
  set_tests_properties(abi PROPERTIES SKIP_RETURN_CODE 77)
  add_test(NAME install COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/consumer/check_install.sh
    ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/install-check)
endif()

# common/, the text layer of the CLI and the device back-ends.
if(TARGET fluxcal_text)
  add_executable(test_text common/test_text.c)
  target_link_libraries(test_text PRIVATE fluxcal_text fluxcal PkgConfig::CMOCKA m)
  target_compile_definitions(test_text PRIVATE _POSIX_C_SOURCE=200809L)
  add_test(NAME text COMMAND test_text)
  add_executable(test_rows common/test_rows.c)
  target_link_libraries(test_rows PRIVATE fluxcal_text fluxcal PkgConfig::CMOCKA m)
  target_compile_definitions(test_rows PRIVATE _POSIX_C_SOURCE=200809L)
  add_test(NAME rows COMMAND test_rows)
  # The same under ThreadSanitizer: the rows reader is the one part of
  # fluxcal that runs threads. clang builds it on its own (every other
  # target has one sanitizer build, and TSan mixes with none of them).
  find_program(FLUXCAL_CLANG NAMES clang clang-14)
  find_program(FLUXCAL_CLANGXX NAMES clang++ clang++-14)
  if(FLUXCAL_CLANG AND FLUXCAL_CLANGXX AND NOT FLUXCAL_SANITIZE)
    set(_dir ${CMAKE_CURRENT_BINARY_DIR}/test_rows_tsan.objects)
    set(_flags -g -O1 -fsanitize=thread -D_POSIX_C_SOURCE=200809L
      -I${PROJECT_SOURCE_DIR}/common -I${PROJECT_SOURCE_DIR}/include ${FLUXCAL_NUMBER_INCLUDES})
    set(_commands COMMAND ${CMAKE_COMMAND} -E make_directory ${_dir}
      COMMAND ${FLUXCAL_CLANGXX} -std=c++17 ${_flags} -c ${PROJECT_SOURCE_DIR}/common/decimal.cc
        -o ${_dir}/decimal.o)
    set(_objects ${_dir}/decimal.o)
    set(_sources ${CMAKE_CURRENT_SOURCE_DIR}/common/test_rows.c)
    foreach(_name numtext lines samples rows)
      list(APPEND _sources ${PROJECT_SOURCE_DIR}/common/${_name}.c)
    endforeach()
    foreach(_source ${_sources})
      get_filename_component(_name ${_source} NAME_WE)
      list(APPEND _commands COMMAND ${FLUXCAL_CLANG} -std=c99 ${_flags} -c ${_source}
        -o ${_dir}/${_name}.o)
      list(APPEND _objects ${_dir}/${_name}.o)
    endforeach()
    add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/test_rows_tsan
      ${_commands}
      COMMAND ${FLUXCAL_CLANGXX} -fsanitize=thread ${_objects} -lcmocka -lm
        -o ${CMAKE_CURRENT_BINARY_DIR}/test_rows_tsan
      DEPENDS ${_sources} ${PROJECT_SOURCE_DIR}/common/decimal.cc
        ${PROJECT_SOURCE_DIR}/common/rows.h ${PROJECT_SOURCE_DIR}/common/samples.h
        ${PROJECT_SOURCE_DIR}/common/lines.h ${PROJECT_SOURCE_DIR}/common/numtext.h
      COMMENT "test_rows under ThreadSanitizer")
    add_custom_target(test_rows_tsan_build ALL DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/test_rows_tsan)
    add_test(NAME rows-tsan COMMAND ${CMAKE_CURRENT_BINARY_DIR}/test_rows_tsan)
    set_tests_properties(rows-tsan PROPERTIES ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1")
  endif()
endif()

if(TARGET fluxcal-cli)
  add_executable(test_cli_io test_cli_io.c)
  target_link_libraries(test_cli_io PRIVATE fluxcal_cli_internal PkgConfig::CMOCKA m)
  add_test(NAME cli_io COMMAND test_cli_io)

  # Golden tests of the command line: exit status, stdout, stderr, files.
  find_package(Python3 COMPONENTS Interpreter REQUIRED)
  foreach(mode paper signals progress locale export threads)
    add_test(NAME cli-e2e-${mode} COMMAND Python3::Interpreter
      ${CMAKE_CURRENT_SOURCE_DIR}/cli/end_to_end.py $<TARGET_FILE:fluxcal-cli> ${mode})
  endforeach()
  add_test(NAME cli-e2e-realdata COMMAND Python3::Interpreter
    ${CMAKE_CURRENT_SOURCE_DIR}/cli/end_to_end.py $<TARGET_FILE:fluxcal-cli> realdata
    ${PROJECT_SOURCE_DIR}/../shared/realdata)
  add_test(NAME cli-report-render COMMAND Python3::Interpreter
    ${CMAKE_CURRENT_SOURCE_DIR}/cli/report_render.py $<TARGET_FILE:fluxcal-cli>)
  set_tests_properties(cli-e2e-realdata cli-report-render PROPERTIES SKIP_RETURN_CODE 77)

  # The device back-ends end to end: emulated instruments under umockdev
  # (tests/device/fakedev.py needs Debian's python3-gi, hence /usr/bin's
  # python) and a pseudo-terminal for the serial line.
  find_program(FLUXCAL_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(NOT FLUXCAL_SYSTEM_PYTHON)
    set(FLUXCAL_SYSTEM_PYTHON ${Python3_EXECUTABLE})
  endif()
  foreach(mode usb-stream usb-over-range usb-faults usb-resync usb-stall usb-unplug usb-timeout usb-absent
          hid-hidraw-a hid-hidraw-b hid-hidraw-c hid-libusb-a hid-libusb-b hid-bad-reports hid-unplug
          hid-fit-apply
          enumerate serial serial-hangup serial-bad-options file)
    add_test(NAME device-${mode} COMMAND ${FLUXCAL_SYSTEM_PYTHON}
      ${CMAKE_CURRENT_SOURCE_DIR}/device/device_e2e.py $<TARGET_FILE_DIR:fluxcal-cli> ${mode})
    set_tests_properties(device-${mode} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
  endforeach()
  file(GLOB _golden_cases CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/golden/*.sh)
  foreach(case ${_golden_cases})
    get_filename_component(name ${case} NAME_WE)
    add_test(NAME cli-${name} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/golden.sh
      $<TARGET_FILE_DIR:fluxcal-cli> ${case})
  endforeach()
endif()
# Instrument software reads what fit writes: every kind, C and C++, as apply.
if(TARGET instrument AND TARGET fluxcal-cli)
  add_test(NAME example-instrument COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/consumer/check_consumers.sh
    $<TARGET_FILE:fluxcal-cli> $<TARGET_FILE:instrument> $<TARGET_FILE:instrument_cpp>
    ${CMAKE_CURRENT_BINARY_DIR}/consumers)
endif()
# The device-to-filter example ends near the simulator's Table 1 bias (53, 26, 81 nT).
if(TARGET online_calibration)
  add_test(NAME example-online-calibration COMMAND online_calibration sim:count=2000 50000)
  set_tests_properties(example-online-calibration PROPERTIES PASS_REGULAR_EXPRESSION
    "2000 readings: bias +5[23]\\.[0-9]+ +2[56]\\.[0-9]+ +8[01]\\.[0-9]+ nT")
endif()
