# SPDX-License-Identifier: GPL-3.0-or-later
add_executable(bench_accuracy accuracy.c)
target_link_libraries(bench_accuracy PRIVATE fluxcal m)
add_executable(bench_speed speed.c)
target_link_libraries(bench_speed PRIVATE fluxcal m)
