/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "internal.h"

size_t fluxcal_entry_before(const double *times, size_t m, double t)
{
    size_t lo = 0, hi = m - 1;
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (times[mid] <= t)
            lo = mid;
        else
            hi = mid;
    }
    return times[hi] <= t ? hi : lo;
}

int fluxcal_reference_at(size_t m, const double *log_t_s, const double *log_nT, double offset_s,
                         double max_gap_s, size_t n, const double *t_s, const double *raw_nT,
                         double *raw_out, double *reference_out, size_t *kept_index, size_t *kept)
{
    size_t i, k, count = 0;
    if (kept == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    *kept = 0;
    if (log_t_s == NULL || log_nT == NULL || m < 2 ||
        (n > 0 && (t_s == NULL || raw_nT == NULL || raw_out == NULL || reference_out == NULL ||
                   kept_index == NULL)))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (!isfinite(offset_s) || isnan(max_gap_s))
        return FLUXCAL_ERR_NONFINITE;
    if (!(max_gap_s > 0.0))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    for (i = 0; i < m; i++) {
        if (!isfinite(log_t_s[i]) || !isfinite(log_nT[i]))
            return FLUXCAL_ERR_NONFINITE;
        if (!(log_nT[i] > 0.0))
            return FLUXCAL_ERR_BAD_REFERENCE;
        if (i > 0 && !(log_t_s[i] > log_t_s[i - 1]))
            return FLUXCAL_ERR_INVALID_ARGUMENT;
    }
    for (k = 0; k < n; k++)
        if (!isfinite(t_s[k]) || !fluxcal_all_finite(raw_nT + 3 * k, 3))
            return FLUXCAL_ERR_NONFINITE;
    for (k = 0; k < n; k++) {
        double t = t_s[k] - offset_s, value;
        size_t at;
        if (!(t >= log_t_s[0] && t <= log_t_s[m - 1]))
            continue;
        at = fluxcal_entry_before(log_t_s, m, t);
        if (t == log_t_s[at]) {
            value = log_nT[at];
        } else {
            double span = log_t_s[at + 1] - log_t_s[at], w = (t - log_t_s[at]) / span;
            if (span > max_gap_s)
                continue;
            value = log_nT[at] + w * (log_nT[at + 1] - log_nT[at]);
        }
        memcpy(raw_out + 3 * count, raw_nT + 3 * k, 3 * sizeof(double));
        reference_out[count] = value;
        kept_index[count] = k;
        count++;
    }
    *kept = count;
    return FLUXCAL_OK;
}
