# SPDX-License-Identifier: GPL-3.0-or-later
# The decoders of what devices send, fuzzed. Two ways:
#  - fuzz-replay-*: the checked-in corpus through each target, with the
#    build's own compiler (and sanitizers, in the sanitized build);
#  - fuzz-*: libFuzzer itself (clang -fsanitize=fuzzer) for a bounded time,
#    FLUXCAL_FUZZ_SECONDS each, when clang is there.
set(FLUXCAL_FUZZ_SECONDS 15 CACHE STRING "How long each libFuzzer target runs in ctest")
set(_decoders ${PROJECT_SOURCE_DIR}/device/usb_frame.c
  ${PROJECT_SOURCE_DIR}/device/hid_descriptor.c)
find_program(FLUXCAL_CLANG NAMES clang clang-14)

foreach(target hid_descriptor usb_frames)
  add_executable(fuzz_replay_${target} replay.c fuzz_${target}.c)
  target_compile_definitions(fuzz_replay_${target} PRIVATE _DEFAULT_SOURCE)
  target_link_libraries(fuzz_replay_${target} PRIVATE fluxcal_device_decoders)
  add_test(NAME fuzz-replay-${target} COMMAND fuzz_replay_${target}
    ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})

  if(FLUXCAL_CLANG AND NOT FLUXCAL_SANITIZE)
    set(_binary ${CMAKE_CURRENT_BINARY_DIR}/fuzz_${target})
    add_custom_command(OUTPUT ${_binary}
      COMMAND ${FLUXCAL_CLANG} -std=c99 -D_DEFAULT_SOURCE -g -O1
        -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
        -I${PROJECT_SOURCE_DIR}/device -I${PROJECT_SOURCE_DIR}/include
        ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${target}.c ${_decoders} -lz -lm -o ${_binary}
      DEPENDS fuzz_${target}.c ${_decoders}
        ${PROJECT_SOURCE_DIR}/device/usb_frame.h ${PROJECT_SOURCE_DIR}/device/hid_descriptor.h
      COMMENT "libFuzzer target fuzz_${target}")
    add_custom_target(fuzz_${target}_build ALL DEPENDS ${_binary})
    add_test(NAME fuzz-${target} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.sh
      ${_binary} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target} ${FLUXCAL_FUZZ_SECONDS})
    set_tests_properties(fuzz-${target} PROPERTIES TIMEOUT 300)
  endif()
endforeach()
# The core's public API (fuzz_core.c): the replay links the library as
# built; the libFuzzer binary compiles the core's sources with clang.
add_executable(fuzz_replay_core replay.c fuzz_core.c)
target_compile_definitions(fuzz_replay_core PRIVATE _DEFAULT_SOURCE)
target_link_libraries(fuzz_replay_core PRIVATE fluxcal m)
add_test(NAME fuzz-replay-core COMMAND fuzz_replay_core ${CMAKE_CURRENT_SOURCE_DIR}/corpus/core)
if(FLUXCAL_CLANG AND NOT FLUXCAL_SANITIZE)
  file(GLOB _core_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/lib/*.c)
  file(GLOB _core_headers CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/lib/*.h
    ${PROJECT_SOURCE_DIR}/include/fluxcal/*.h)
  set(_binary ${CMAKE_CURRENT_BINARY_DIR}/fuzz_core)
  add_custom_command(OUTPUT ${_binary}
    COMMAND ${FLUXCAL_CLANG} -std=c99 -g -O1 -DFLUXCAL_STATIC_DEFINE
      -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
      -I${PROJECT_SOURCE_DIR}/include -I${PROJECT_SOURCE_DIR}/lib -I${GSL_INCLUDE_DIR}
      ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_core.c ${_core_sources} ${FLUXCAL_IGRF_TABLE}
      -lgsl -lgslcblas -lm -o ${_binary}
    DEPENDS fuzz_core.c ${_core_sources} ${_core_headers} fluxcal_objects
    COMMENT "libFuzzer target fuzz_core")
  add_custom_target(fuzz_core_build ALL DEPENDS ${_binary})
  add_dependencies(fuzz_core_build fluxcal_objects)
  add_test(NAME fuzz-core COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.sh
    ${_binary} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/core ${FLUXCAL_FUZZ_SECONDS})
  set_tests_properties(fuzz-core PROPERTIES TIMEOUT 300)
endif()

# The text layer (common/) and the calibration file reader (file/): numbers,
# sample files, calibration files. The replays link the libraries as built;
# the libFuzzer binaries compile the readers' sources with clang (C) and
# clang++ (common/'s Dragonbox and fast_float glue, header-only).
set(_text_targets numbers samples)
if(TARGET fluxcal-file)
  list(APPEND _text_targets calfile)
endif()
foreach(target ${_text_targets})
  add_executable(fuzz_replay_${target} replay.c fuzz_${target}.c)
  target_compile_definitions(fuzz_replay_${target} PRIVATE _POSIX_C_SOURCE=200809L)
  if(target STREQUAL "calfile")
    target_link_libraries(fuzz_replay_${target} PRIVATE fluxcal-file m)
  else()
    target_link_libraries(fuzz_replay_${target} PRIVATE fluxcal_text)
  endif()
  add_test(NAME fuzz-replay-${target} COMMAND fuzz_replay_${target}
    ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
endforeach()
find_program(FLUXCAL_CLANGXX NAMES clang++ clang++-14)
if(FLUXCAL_CLANG AND FLUXCAL_CLANGXX AND NOT FLUXCAL_SANITIZE)
  set(_flags -g -O1 -fno-sanitize-recover=undefined -D_POSIX_C_SOURCE=200809L
    -I${PROJECT_SOURCE_DIR}/common -I${PROJECT_SOURCE_DIR}/file -I${PROJECT_SOURCE_DIR}/include)
  set(_objects_flags ${_flags} -fsanitize=fuzzer-no-link,address,undefined)
  set(_common ${PROJECT_SOURCE_DIR}/common)
  foreach(target ${_text_targets})
    set(_binary ${CMAKE_CURRENT_BINARY_DIR}/fuzz_${target})
    set(_dir ${CMAKE_CURRENT_BINARY_DIR}/fuzz_${target}.objects)
    if(target STREQUAL "calfile")
      file(GLOB _c_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/file/*.c)
      list(APPEND _c_sources ${_common}/textout.c ${_common}/outfile.c ${_common}/numtext.c)
      set(_libraries $<TARGET_FILE:fluxcal> -Wl,-rpath,$<TARGET_FILE_DIR:fluxcal> -ljansson -lm)
    else()
      set(_c_sources ${_common}/numtext.c ${_common}/lines.c ${_common}/samples.c
        ${_common}/rows.c)
      set(_libraries -pthread -lm)
    endif()
    set(_objects ${_dir}/harness.o ${_dir}/decimal.o)
    set(_commands COMMAND ${CMAKE_COMMAND} -E make_directory ${_dir}
      COMMAND ${FLUXCAL_CLANG} -std=c99 ${_objects_flags} -c
        ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${target}.c -o ${_dir}/harness.o
      COMMAND ${FLUXCAL_CLANGXX} -std=c++17 ${_objects_flags} ${FLUXCAL_NUMBER_INCLUDES}
        -c ${_common}/decimal.cc
        -o ${_dir}/decimal.o)
    foreach(source ${_c_sources})
      get_filename_component(_name ${source} NAME_WE)
      list(APPEND _commands COMMAND ${FLUXCAL_CLANG} -std=c99 ${_objects_flags} -c ${source}
        -o ${_dir}/${_name}.o)
      list(APPEND _objects ${_dir}/${_name}.o)
    endforeach()
    add_custom_command(OUTPUT ${_binary}
      ${_commands}
      COMMAND ${FLUXCAL_CLANGXX} ${_flags} -fsanitize=fuzzer,address,undefined ${_objects}
        ${_libraries} -o ${_binary}
      DEPENDS fuzz_${target}.c ${_c_sources} ${_common}/decimal.cc ${_common}/numtext.h
        ${_common}/samples.h ${_common}/lines.h ${_common}/rows.h
        ${PROJECT_SOURCE_DIR}/file/file_internal.h ${PROJECT_SOURCE_DIR}/include/fluxcal/file.h
      COMMENT "libFuzzer target fuzz_${target}")
    add_custom_target(fuzz_${target}_build ALL DEPENDS ${_binary})
    if(target STREQUAL "calfile")
      add_dependencies(fuzz_${target}_build fluxcal)
    endif()
    add_test(NAME fuzz-${target} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.sh
      ${_binary} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target} ${FLUXCAL_FUZZ_SECONDS})
    set_tests_properties(fuzz-${target} PROPERTIES TIMEOUT 300)
  endforeach()
endif()
if(NOT FLUXCAL_CLANG)
  message(STATUS "fluxcal: no clang; the libFuzzer runs are not built (the corpus replays are)")
endif()
