# SPDX-License-Identifier: GPL-3.0-or-later
add_executable(paper_simulation paper_simulation.c)
target_link_libraries(paper_simulation PRIVATE fluxcal m)
if(TARGET fluxcal-device)
  add_executable(online_calibration online_calibration.c)
  target_link_libraries(online_calibration PRIVATE fluxcal fluxcal-device)
endif()
