# SPDX-License-Identifier: GPL-3.0-or-later
# Simulated acquisitions shared by the tests and the bench.
add_library(fluxcal_scenarios STATIC scenario.c)
target_include_directories(fluxcal_scenarios PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fluxcal_scenarios PUBLIC fluxcal m)
