/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_TESTS_SUPPORT_H
#define FLUXCAL_TESTS_SUPPORT_H

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include <fluxcal/fluxcal.h>

#define DEG (3.14159265358979323846 / 180.0)

/* cmocka 1.1.5 (Debian bookworm) has no assert_double_equal. */
#define assert_near(actual, expected, tolerance)                                                   \
    do {                                                                                           \
        double a_ = (actual), e_ = (expected), t_ = (tolerance);                                   \
        if (!(fabs(a_ - e_) <= t_)) {                                                              \
            print_error("%s = %.17g, expected %.17g +- %.3g\n", #actual, a_, e_, t_);              \
            fail();                                                                                \
        }                                                                                          \
    } while (0)

#define assert_status(call, expected)                                                              \
    do {                                                                                           \
        int rc_ = (call);                                                                          \
        if (rc_ != (expected)) {                                                                   \
            print_error("%s returned %s (%d), expected %s\n", #call,                               \
                        fluxcal_status_name(rc_) ? fluxcal_status_name(rc_) : "?", rc_,            \
                        #expected);                                                                \
            fail();                                                                                \
        }                                                                                          \
    } while (0)

/* A simulated run in malloc'd arrays (free with sim_run_free). */
typedef struct sim_run {
    size_t n;
    double *raw, *reference, *truth;
} sim_run;

static inline sim_run sim_run_make(const fluxcal_sim_options *o)
{
    sim_run r;
    void *ws = malloc(fluxcal_sim_workspace_size());
    fluxcal_sim *sim;
    size_t got = 0;
    r.n = o->count;
    r.raw = malloc(3 * r.n * sizeof(double));
    r.reference = malloc(r.n * sizeof(double));
    r.truth = malloc(3 * r.n * sizeof(double));
    assert_non_null(ws);
    assert_non_null(r.raw);
    assert_non_null(r.reference);
    assert_non_null(r.truth);
    assert_status(fluxcal_sim_init(ws, fluxcal_sim_workspace_size(), o, &sim), FLUXCAL_OK);
    assert_status(fluxcal_sim_read(sim, r.n, r.raw, r.reference, NULL, r.truth, &got), FLUXCAL_OK);
    assert_int_equal(got, r.n);
    free(ws);
    return r;
}

static inline void sim_run_free(sim_run *r)
{
    free(r->raw);
    free(r->reference);
    free(r->truth);
}

static inline fluxcal_sim_options sim_defaults(unsigned long seed, size_t count)
{
    fluxcal_sim_options o;
    fluxcal_sim_options_init(&o, FLUXCAL_SIM_OPTIONS_VERSION);
    o.seed = seed;
    o.count = count;
    return o;
}

/* Each estimated parameter within k of its own reported 1-sigma of the truth. */
static inline void assert_within_sigma(const fluxcal_params *truth, const fluxcal_params *est,
                                       const double *covariance, double k)
{
    double t[9], e[9];
    int i;
    fluxcal_params_to_vector(truth, t);
    fluxcal_params_to_vector(est, e);
    for (i = 0; i < 9; i++) {
        double sd = sqrt(covariance[i * 9 + i]);
        assert_true(sd > 0.0 && isfinite(sd));
        if (!(fabs(e[i] - t[i]) <= k * sd)) {
            print_error("parameter %d: estimate %.12g, truth %.12g, 1-sigma %.3g\n", i, e[i], t[i],
                        sd);
            fail();
        }
    }
}

/* fluxcal_calibrate() with these options in a workspace of its own. */
static inline int calibrate_with(const fluxcal_calibrate_options *o, size_t n, const double *raw,
                                 const double *reference, fluxcal_calibrate_result *r)
{
    size_t size = fluxcal_calibrate_workspace_size_for(o, n);
    void *ws = malloc(size);
    int rc;
    assert_non_null(ws);
    fluxcal_calibrate_result_init(r, FLUXCAL_CALIBRATE_RESULT_VERSION);
    rc = fluxcal_calibrate(o, n, raw, reference, ws, size, r);
    free(ws);
    return rc;
}

/* ... with its defaults but the method, the field and the noise (0:
 * estimated). */
static inline int calibrate(int method, double field, size_t n, const double *raw,
                            const double *reference, double noise, fluxcal_calibrate_result *r)
{
    fluxcal_calibrate_options o;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.method = method;
    o.field_nT = field;
    o.noise_nT = noise;
    return calibrate_with(&o, n, raw, reference, r);
}

#endif
