/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_REFERENCE_H
#define FLUXCAL_REFERENCE_H

#include <stddef.h>

#include "export.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A scalar magnetometer's log (an optical-pump or Overhauser instrument
 * beside the fluxgate, on its own clock and rate) as the per-sample
 * reference of fluxcal_calibrate(): |B| at each reading's time by linear
 * interpolation between the log's two entries around it.
 *
 * The log: m >= 2 entries, log_t_s strictly increasing, log_nT > 0. Its
 * times plus offset_s are on the readings' clock (a log that runs 2 s
 * behind: offset_s = 2). The readings: n of them, raw_nT (3 each) at t_s,
 * in any order. A reading is kept when it lies within the log's span and
 * not inside a gap between entries longer than max_gap_s (> 0); one that
 * falls on an entry's time exactly is kept whatever the gaps beside it.
 *
 * The kept readings go, in their order, into raw_out (3 each) and their
 * |B| into reference_out, their indices among the n into kept_index (n
 * entries each, caller memory; raw_out may not be raw_nT); *kept gets the
 * count, n - *kept were dropped. fluxcal_calibrate() then takes raw_out
 * and reference_out, and kept_index maps what it reports per reading
 * (fluxcal_calibrate_outliers) back to the readings given here.
 *
 * FLUXCAL_ERR_INVALID_ARGUMENT for m < 2, log times that do not increase,
 * a max_gap_s that is not positive, or a NULL pointer;
 * FLUXCAL_ERR_NONFINITE for a NaN or infinite time, reading or offset;
 * FLUXCAL_ERR_BAD_REFERENCE for a log value that is not positive. On an
 * error nothing is written but *kept = 0. */
FLUXCAL_API int fluxcal_reference_at(size_t m, const double *log_t_s, const double *log_nT,
                                     double offset_s, double max_gap_s, size_t n, const double *t_s,
                                     const double *raw_nT, double *raw_out, double *reference_out,
                                     size_t *kept_index, size_t *kept);

#ifdef __cplusplus
}
#endif

#endif
