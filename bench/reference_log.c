/* SPDX-License-Identifier: GPL-3.0-or-later */
/* A separate reference log (fit --reference, fluxcal_reference_at): a
 * fluxgate beside a scalar magnetometer that logs |B| at a tenth of its
 * rate on a clock of its own, through a field that varies, calibrated
 * against the log interpolated to each reading. The figure is the ratio of
 * calibration errors (RMS over seeds of the corrected field's vector error)
 * to the fit that knows the true |B| at every reading; the target
 * is 1.25 at most. A log whose own noise rivals the sensor's loses that
 * much information however it is interpolated, so the fit against a
 * reference of the log's noise at every reading is shown too. Rows vary the
 * log's rate, noise, clock offset and gaps, and the field's swing; the last
 * column ignores the clock offset, to show what it is worth. Usage:
 * bench_reference_log [SEEDS] (default 200). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <fluxcal/fluxcal.h>

#include "scenario.h"

typedef struct log_row {
    const char *name;
    double log_hz, offset_s, amplitude_nT, period_s, log_noise_nT, gap_s;
} log_row;

static const log_row rows[] = {
    {"1 Hz log, 2.5 s behind, 20 nT swing over 5 min, 10 s gap", 1.0, 2.5, 20.0, 300.0, 0.05, 10.0},
    {"1 Hz log, in step, quiet field (no swing)", 1.0, 0.0, 0.0, 300.0, 0.05, 0.0},
    {"0.2 Hz log, 2.5 s behind, 20 nT swing over 5 min", 0.2, 2.5, 20.0, 300.0, 0.05, 0.0},
    {"1 Hz log of 1 nT noise, 100 nT swing over 2 min", 1.0, 2.5, 100.0, 120.0, 1.0, 0.0},
};

static double fit_error(size_t n, const double *raw, const double *reference,
                        const fluxcal_params *truth)
{
    fluxcal_calibrate_options o;
    fluxcal_calibrate_result r;
    size_t size = fluxcal_calibrate_workspace_size();
    void *ws = malloc(size);
    double error = NAN;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    fluxcal_calibrate_result_init(&r, FLUXCAL_CALIBRATE_RESULT_VERSION);
    if (ws != NULL && fluxcal_calibrate(&o, n, raw, reference, ws, size, &r) == FLUXCAL_OK)
        error = scenario_field_error(truth, &r.params, 50000.0);
    free(ws);
    return error;
}

int main(int argc, char **argv)
{
    unsigned long seeds = argc > 1 ? strtoul(argv[1], NULL, 10) : 200, seed;
    size_t i;
    printf("%lu seeds per row; 3000 readings at 10 Hz, 1 nT noise; calibration error RMS (nT)\n\n",
           seeds);
    printf("| case | with the log | with the true field | ratio (target <= 1.25) | with the log's "
           "noise at every reading | readings dropped | clock offset ignored |\n"
           "|---|---|---|---|---|---|---|\n");
    for (i = 0; i < sizeof rows / sizeof rows[0]; i++) {
        double sum_log = 0.0, sum_truth = 0.0, sum_noisy = 0.0, sum_ignored = 0.0, dropped = 0.0;
        double max_gap = fmax(5.0, 2.5 / rows[i].log_hz);
        unsigned long failed = 0;
        for (seed = 1; seed <= seeds; seed++) {
            log_scenario s;
            log_run run;
            scenario_rng rng;
            double *raw, *ref, e_log, e_truth, e_noisy, e_ignored;
            size_t *index, kept;
            memset(&s, 0, sizeof s);
            s.n = 3000;
            s.rate_hz = 10.0;
            s.log_hz = rows[i].log_hz;
            s.offset_s = rows[i].offset_s;
            s.field_nT = 50000.0;
            s.amplitude_nT = rows[i].amplitude_nT;
            s.period_s = rows[i].period_s;
            s.noise_nT = 1.0;
            s.log_noise_nT = rows[i].log_noise_nT;
            s.gap_from_s = 100.0;
            s.gap_to_s = 100.0 + rows[i].gap_s;
            fluxcal_params_paper_table1(&s.truth);
            scenario_rng_seed(&rng, seed);
            raw = malloc(3 * s.n * sizeof *raw);
            ref = malloc(s.n * sizeof *ref);
            index = malloc(s.n * sizeof *index);
            if (raw == NULL || ref == NULL || index == NULL ||
                log_scenario_make(&s, &rng, &run) != 0) {
                fprintf(stderr, "bench_reference_log: out of memory\n");
                return 1;
            }
            e_truth = fit_error(run.n, run.raw, run.field_nT, &s.truth);
            for (kept = 0; kept < run.n; kept++)
                ref[kept] = run.field_nT[kept] + s.log_noise_nT * scenario_gaussian(&rng);
            e_noisy = fit_error(run.n, run.raw, ref, &s.truth);
            fluxcal_reference_at(run.m, run.log_t, run.log_nT, s.offset_s, max_gap, run.n, run.t,
                                 run.raw, raw, ref, index, &kept);
            e_log = fit_error(kept, raw, ref, &s.truth);
            dropped += (double)(run.n - kept);
            fluxcal_reference_at(run.m, run.log_t, run.log_nT, 0.0, max_gap, run.n, run.t, run.raw,
                                 raw, ref, index, &kept);
            e_ignored = fit_error(kept, raw, ref, &s.truth);
            if (isnan(e_log) || isnan(e_truth) || isnan(e_noisy) || isnan(e_ignored))
                failed++;
            else {
                sum_log += e_log * e_log;
                sum_truth += e_truth * e_truth;
                sum_noisy += e_noisy * e_noisy;
                sum_ignored += e_ignored * e_ignored;
            }
            log_run_free(&run);
            free(raw);
            free(ref);
            free(index);
        }
        seed = seeds - failed;
        printf("| %s | %.4f | %.4f | %.3f | %.4f | %.0f | %.4f |%s\n", rows[i].name,
               sqrt(sum_log / (double)seed), sqrt(sum_truth / (double)seed),
               sqrt(sum_log / sum_truth), sqrt(sum_noisy / (double)seed), dropped / (double)seeds,
               sqrt(sum_ignored / (double)seed), failed ? " (some fits refused)" : "");
    }
    return 0;
}
