# SPDX-License-Identifier: GPL-3.0-or-later
# The text layer cli/ and device/ share, as a static library of their own
# (lib/ never links it: the core reads no text): one number grammar, both
# ways, and one sample-file reader. Position-independent and hidden, for
# libfluxcal-device.
find_package(Threads REQUIRED)
add_library(fluxcal_text STATIC numtext.c decimal.cc textout.c outfile.c lines.c samples.c rows.c)
# No exceptions (Dragonbox and fast_float throw none): nothing of the C++
# runtime is needed, so libfluxcal-file links as C.
set_source_files_properties(decimal.cc PROPERTIES COMPILE_OPTIONS "-fno-exceptions;-fno-rtti")
# poll() and read() for the descriptor source
target_compile_definitions(fluxcal_text PRIVATE _POSIX_C_SOURCE=200809L)
set_target_properties(fluxcal_text PROPERTIES
  POSITION_INDEPENDENT_CODE ON
  C_VISIBILITY_PRESET hidden
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON
  CXX_STANDARD 17
  CXX_EXTENSIONS OFF)
target_include_directories(fluxcal_text PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# Both header-only here: their headers, and nothing of theirs to link (or
# to name in the link interface cli/ and device/ see).
target_include_directories(fluxcal_text PRIVATE
  $<TARGET_PROPERTY:dragonbox::dragonbox,INTERFACE_INCLUDE_DIRECTORIES>
  $<TARGET_PROPERTY:FastFloat::fast_float,INTERFACE_INCLUDE_DIRECTORIES>)
target_link_libraries(fluxcal_text PUBLIC Threads::Threads m)
