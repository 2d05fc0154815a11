/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_LIB_IGRF_TABLE_H
#define FLUXCAL_LIB_IGRF_TABLE_H

/* IGRF-14's coefficients as data/igrf14.shc holds them (igrf_table.c is
 * generated from it): degree 1 to 13, 27 epochs from 1900.0 to 2030.0. */
enum { IGRF_DEGREE = 13, IGRF_EPOCHS = 27, IGRF_ROWS = 195 };

typedef struct igrf_row {
    int n, m; /* m < 0: h of order -m; else g */
    double value[IGRF_EPOCHS];
} igrf_row;

extern const double igrf_epochs[IGRF_EPOCHS];
extern const igrf_row igrf_rows[IGRF_ROWS];

#endif
