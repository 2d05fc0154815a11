/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Speed of the core on this machine: batch fit of 80 and of 10^6 samples,
 * the whole pipeline (fluxcal_calibrate) against the bare fit it runs, EKF
 * updates (the default filter, from its global start, and the paper's
 * filter alone) and corrections per second.
 *
 * usage: bench_speed                 all figures, one line each
 *        bench_speed --fit-file F N  time fluxcal_fit on N samples read from
 *                                    F (raw float64 x,y,z triples) with a
 *                                    constant 50000 nT field; prints seconds
 *                                    per fit (for compare_numpy.py) */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <fluxcal/fluxcal.h>

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double *simulate(size_t n)
{
    static double ws[1024];
    double *raw = malloc(3 * n * sizeof(double));
    fluxcal_sim_options o;
    fluxcal_sim *sim;
    size_t got;
    fluxcal_sim_options_init(&o, FLUXCAL_SIM_OPTIONS_VERSION);
    o.count = n;
    if (raw == NULL || fluxcal_sim_init(ws, sizeof ws, &o, &sim) != FLUXCAL_OK ||
        fluxcal_sim_read(sim, n, raw, NULL, NULL, NULL, &got) != FLUXCAL_OK || got != n) {
        fprintf(stderr, "bench_speed: simulation failed\n");
        exit(1);
    }
    return raw;
}

/* One fit of n readings in a constant 50000 nT field: the bare fit, or the
 * pipeline around it. Returns the library's status. */
typedef int (*fit_call)(const double *raw, size_t n);

static int bare_fit(const double *raw, size_t n)
{
    static double ws[8192];
    fluxcal_fit_options o;
    fluxcal_fit_result r;
    fluxcal_fit_options_init(&o, FLUXCAL_FIT_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    fluxcal_fit_result_init(&r, FLUXCAL_FIT_RESULT_VERSION);
    return fluxcal_fit(&o, n, raw, NULL, ws, sizeof ws, &r);
}

static int pipeline_fit(const double *raw, size_t n)
{
    static double ws[8192];
    fluxcal_calibrate_options o;
    fluxcal_calibrate_result r;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    fluxcal_calibrate_result_init(&r, FLUXCAL_CALIBRATE_RESULT_VERSION);
    return fluxcal_calibrate(&o, n, raw, NULL, ws, sizeof ws, &r);
}

/* Seconds per call, the best of `rounds` rounds of `reps` calls each. */
static double time_calls(fit_call call, const double *raw, size_t n, int reps, int rounds)
{
    double best = 1e300;
    int i, k;
    for (k = 0; k < rounds; k++) {
        double t0 = now(), t;
        for (i = 0; i < reps; i++)
            if (call(raw, n) != FLUXCAL_OK) {
                fprintf(stderr, "bench_speed: fit failed\n");
                exit(1);
            }
        t = (now() - t0) / reps;
        best = t < best ? t : best;
    }
    return best;
}

/* Updates per second of a filter over n samples, best of 3. */
static double ekf_rate(const fluxcal_ekf_options *o, const double *raw, size_t n)
{
    double mem[FLUXCAL_EKF_WORKSPACE_MAX / sizeof(double)], best = 0.0;
    fluxcal_ekf *ekf;
    int k;
    for (k = 0; k < 3; k++) {
        double t0 = now(), rate;
        if (fluxcal_ekf_init(mem, sizeof mem, o, &ekf) != FLUXCAL_OK ||
            fluxcal_ekf_update_n(ekf, n, raw, NULL, NULL) != FLUXCAL_OK) {
            fprintf(stderr, "bench_speed: EKF failed\n");
            exit(1);
        }
        rate = (double)n / (now() - t0);
        best = rate > best ? rate : best;
    }
    return best;
}

static int fit_file(const char *path, size_t n)
{
    FILE *f = fopen(path, "rb");
    double *raw = malloc(3 * n * sizeof(double));
    if (f == NULL || raw == NULL || fread(raw, sizeof(double), 3 * n, f) != 3 * n) {
        fprintf(stderr, "bench_speed: cannot read %zu samples from %s\n", n, path);
        return 1;
    }
    fclose(f);
    printf("%.9g\n", time_calls(bare_fit, raw, n, n <= 1000 ? 2000 : 3, 5));
    free(raw);
    return 0;
}

int main(int argc, char **argv)
{
    enum { BIG = 1000000, CORR = 100000 };
    double *raw80, *raw_big, *out, t0, t, corr_cache, corr_stream;
    double ekf_mem[FLUXCAL_EKF_WORKSPACE_MAX / sizeof(double)];
    fluxcal_ekf_options eo;
    fluxcal_ekf *ekf;
    fluxcal_params p;
    int i;

    if (argc == 4 && strcmp(argv[1], "--fit-file") == 0)
        return fit_file(argv[2], (size_t)strtoul(argv[3], NULL, 10));
    if (argc != 1) {
        fprintf(stderr, "usage: bench_speed [--fit-file FILE N]\n");
        return 2;
    }

    raw80 = simulate(80);
    raw_big = simulate(BIG);
    out = malloc(3 * BIG * sizeof(double));

    {
        /* interleaved, so that both see the same machine, and the best of
         * many short rounds, which a shared machine's noise cannot lower */
        double fit80 = 1e300, cal80 = 1e300;
        for (i = 0; i < 25; i++) {
            double a = time_calls(bare_fit, raw80, 80, 400, 1);
            double b = time_calls(pipeline_fit, raw80, 80, 400, 1);
            fit80 = a < fit80 ? a : fit80;
            cal80 = b < cal80 ? b : cal80;
        }
        printf("batch fit, 80 samples:     %8.2f us (fluxcal_fit)\n", 1e6 * fit80);
        printf("pipeline, 80 samples:      %8.2f us (fluxcal_calibrate: the fit, figures, "
               "coverage before and after; %.1f %% more)\n",
               1e6 * cal80, 100.0 * (cal80 / fit80 - 1.0));
    }
    printf("batch fit, 10^6 samples:   %8.3f s (workspace %zu bytes, any n)\n",
           time_calls(bare_fit, raw_big, BIG, 1, 3), fluxcal_fit_workspace_size());

    fluxcal_ekf_options_init(&eo, FLUXCAL_EKF_OPTIONS_VERSION);
    eo.field_nT = 50000.0;
    printf("EKF, default (global start): %6.2f million updates/s (10^6 samples)\n",
           ekf_rate(&eo, raw_big, BIG) / 1e6);
    printf("EKF, default, first 1000:  %8.2f million updates/s (mostly the quadric stage)\n",
           ekf_rate(&eo, raw_big, 1000) / 1e6);
    eo.start = FLUXCAL_EKF_START_INITIAL;
    eo.estimate_noise = 0;
    eo.gate = 0.0;
    printf("EKF, the paper's filter alone: %4.2f million updates/s\n",
           ekf_rate(&eo, raw_big, BIG) / 1e6);
    eo.start = FLUXCAL_EKF_START_GLOBAL;
    fluxcal_ekf_init(ekf_mem, sizeof ekf_mem, &eo, &ekf);
    fluxcal_ekf_update_n(ekf, 2000, raw_big, NULL, NULL);
    fluxcal_ekf_estimate(ekf, &p);
    t0 = now();
    for (i = 0; i < 200; i++)
        fluxcal_correct_n(&p, CORR, raw_big, out);
    t = now() - t0;
    corr_cache = 200.0 * CORR / t;
    t0 = now();
    for (i = 0; i < 20; i++)
        fluxcal_correct_n(&p, BIG, raw_big, out);
    t = now() - t0;
    corr_stream = 20.0 * BIG / t;
    printf("correction, in cache:      %8.1f million samples/s (10^5-sample blocks)\n",
           corr_cache / 1e6);
    printf("correction, from memory:   %8.1f million samples/s (10^6 samples, 48 MB moved)\n",
           corr_stream / 1e6);
    free(raw80);
    free(raw_big);
    free(out);
    return 0;
}
