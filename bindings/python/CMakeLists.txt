# SPDX-License-Identifier: GPL-3.0-or-later
# In this tree the package is tested from its sources against the library
# just built (pip builds its own copy through pyproject.toml, with
# FLUXCAL_PYTHON_PACKAGE): this registers the pytest suite with ctest, with
# two helpers in C it needs (the struct layouts as the compiler sees them,
# and an incompatible library to be refused).
set(FLUXCAL_PYTHON "" CACHE FILEPATH
    "Python with numpy and pytest for the binding's tests (default: the first python3)")
if(NOT FLUXCAL_PYTHON)
  find_package(Python3 COMPONENTS Interpreter REQUIRED)
  set(_python ${Python3_EXECUTABLE})
else()
  set(_python ${FLUXCAL_PYTHON})
endif()

add_executable(python_layout_probe tests/layout_probe.c)
target_link_libraries(python_layout_probe PRIVATE fluxcal-file fluxcal)

# Every name libfluxcal exports, answering version 2.0.0: a library this
# package must refuse to load.
add_library(python_fake_v2 SHARED tests/fake_library.c)
set_target_properties(python_fake_v2 PROPERTIES OUTPUT_NAME fluxcal_fake_v2)

# An instrumented libfluxcal loads only into a process whose first library
# is the sanitizer runtime; Python's own allocations at exit are not ours
# to report, so leak checking is off there (the C suites keep it).
set(_sanitizer_env "")
if(FLUXCAL_SANITIZE MATCHES "address")
  execute_process(COMMAND ${CMAKE_C_COMPILER} -print-file-name=libasan.so
                  OUTPUT_VARIABLE _libasan OUTPUT_STRIP_TRAILING_WHITESPACE)
  set(_sanitizer_env ";LD_PRELOAD=${_libasan};ASAN_OPTIONS=detect_leaks=0:abort_on_error=1")
endif()

execute_process(COMMAND ${_python} -c "import numpy, pytest"
                RESULT_VARIABLE _python_ready OUTPUT_QUIET ERROR_QUIET)
if(_python_ready EQUAL 0)
  add_test(NAME python-bindings
    COMMAND ${_python} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python-bindings PROPERTIES ENVIRONMENT
    "FLUXCAL_LIBRARY=$<TARGET_FILE:fluxcal>;FLUXCAL_FILE_LIBRARY=$<TARGET_FILE:fluxcal-file>;PYTHONPATH=${CMAKE_CURRENT_SOURCE_DIR}/src;FLUXCAL_LAYOUT_PROBE=$<TARGET_FILE:python_layout_probe>;FLUXCAL_FAKE_V2=$<TARGET_FILE:python_fake_v2>;FLUXCAL_CLI=$<$<TARGET_EXISTS:fluxcal-cli>:$<TARGET_FILE:fluxcal-cli>>;FLUXCAL_SOURCE_DIR=${PROJECT_SOURCE_DIR}${_sanitizer_env}")
else()
  add_test(NAME python-bindings COMMAND ${_python} -c
    "import sys; print('skipped: ${_python} has no numpy or pytest (scripts/test.sh makes a venv with both)'); sys.exit(77)")
  set_tests_properties(python-bindings PROPERTIES SKIP_RETURN_CODE 77)
endif()
