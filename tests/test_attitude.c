/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The attitude-aided vector calibration (calibrate.h, options version 6):
 * the vehicle's attitude per reading and the field in NED make a vector
 * reference in the body frame; the fit finds the nine parameters and the
 * mounting rotation. Simulated vehicles whose truth is known: full
 * coverage and an aircraft's (pitch -5..10 deg, roll +-30 deg, every
 * heading), the NED field exact or known only to its 1-sigma. */
#include "support.h"

#include "scenario.h"

#define PI 3.14159265358979323846
/* A mounting: the sensor's frame from the body's, R = Rz(yaw) Ry(pitch) Rx(roll). */
static const double MOUNT_RAD[3] = {2.0 * DEG, -1.5 * DEG, 3.0 * DEG};
static const double NED_NT[3] = {17000.0, 1200.0, 46000.0};

typedef struct vehicle {
    size_t n;
    double *q, *raw;
} vehicle;

/* n readings of Table 1's sensor, mounted by MOUNT_RAD, noise 1 nT per
 * axis, in a field whose NED vector is true_ned; aircraft: an aircraft's
 * attitudes, else any. */
static vehicle fly(unsigned long seed, size_t n, int aircraft, const double true_ned[3])
{
    scenario_rng rng;
    vehicle v;
    fluxcal_params truth;
    double mount[9], *u;
    size_t k;
    int i;
    scenario_rng_seed(&rng, seed);
    v.n = n;
    v.q = malloc(4 * n * sizeof *v.q);
    v.raw = malloc(3 * n * sizeof *v.raw);
    u = malloc(3 * n * sizeof *u);
    assert_true(v.q != NULL && v.raw != NULL && u != NULL);
    fluxcal_params_paper_table1(&truth);
    scenario_rotation(MOUNT_RAD, mount);
    for (k = 0; k < n; k++) {
        double roll, pitch, yaw, c[9], body[3];
        if (aircraft) {
            roll = (scenario_uniform(&rng) * 60.0 - 30.0) * DEG;
            pitch = (scenario_uniform(&rng) * 15.0 - 5.0) * DEG;
            yaw = scenario_uniform(&rng) * 2.0 * PI;
        } else {
            roll = (scenario_uniform(&rng) * 2.0 - 1.0) * PI;
            pitch = asin(scenario_uniform(&rng) * 2.0 - 1.0);
            yaw = scenario_uniform(&rng) * 2.0 * PI;
        }
        assert_status(fluxcal_quaternion_from_euler(roll, pitch, yaw, v.q + 4 * k), FLUXCAL_OK);
        /* the body-frame field C^T f, C = Rz(yaw) Ry(pitch) Rx(roll) */
        {
            const double rpy[3] = {roll, pitch, yaw};
            scenario_rotation(rpy, c);
        }
        for (i = 0; i < 3; i++)
            body[i] = c[i] * true_ned[0] + c[3 + i] * true_ned[1] + c[6 + i] * true_ned[2];
        for (i = 0; i < 3; i++)
            u[3 * k + i] = mount[3 * i] * body[0] + mount[3 * i + 1] * body[1] +
                           mount[3 * i + 2] * body[2] + scenario_gaussian(&rng);
    }
    assert_status(fluxcal_forward_n(&truth, n, u, v.raw), FLUXCAL_OK);
    free(u);
    return v;
}

static void land(vehicle *v)
{
    free(v->q);
    free(v->raw);
}

static int fit_vehicle(const vehicle *v, const double ned[3], double field_sigma,
                       fluxcal_calibrate_result *r)
{
    fluxcal_calibrate_options o;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.attitude_q = v->q;
    memcpy(o.field_ned_nT, ned, sizeof o.field_ned_nT);
    o.field_sigma_nT = field_sigma;
    return calibrate_with(&o, v->n, v->raw, NULL, r);
}

/* Full coverage: the mounting and the nine within 4 sigma; the record says
 * where its reference came from, and corrects into the body frame. */
static void test_mounting_recovered(void **state)
{
    vehicle v = fly(1, 400, 0, NED_NT);
    fluxcal_calibrate_result r;
    fluxcal_params truth;
    double out[3];
    int i;
    (void)state;
    fluxcal_params_paper_table1(&truth);
    assert_status(fit_vehicle(&v, NED_NT, 0.0, &r), FLUXCAL_OK);
    assert_int_equal(r.reference, FLUXCAL_REFERENCE_ATTITUDE);
    assert_int_equal(r.calibration.reference, FLUXCAL_REFERENCE_ATTITUDE);
    assert_int_equal(r.calibration.kind, FLUXCAL_KIND_VECTOR);
    assert_string_equal(fluxcal_reference_name(FLUXCAL_REFERENCE_ATTITUDE), "attitude");
    assert_near(r.calibration.field_nT,
                sqrt(17000.0 * 17000.0 + 1200.0 * 1200.0 + 46000.0 * 46000.0), 1e-6);
    assert_within_sigma(&truth, &r.params, r.covariance, 4.0);
    for (i = 0; i < 3; i++)
        assert_near(r.calibration.rotation_rad[i], MOUNT_RAD[i],
                    4.0 * r.calibration.rotation_stddev_rad[i]);
    /* the correction gives the field in the body frame */
    assert_status(fluxcal_calibration_correct_n(&r.calibration, 1, v.raw, NULL, out), FLUXCAL_OK);
    {
        double c[9], rpy[3], body[3];
        const double *q = v.q;
        /* roll, pitch, yaw of the first attitude, back from its quaternion */
        rpy[0] = atan2(2.0 * (q[0] * q[1] + q[2] * q[3]), 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]));
        rpy[1] = asin(2.0 * (q[0] * q[2] - q[3] * q[1]));
        rpy[2] = atan2(2.0 * (q[0] * q[3] + q[1] * q[2]), 1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]));
        scenario_rotation(rpy, c);
        for (i = 0; i < 3; i++)
            body[i] = c[i] * NED_NT[0] + c[3 + i] * NED_NT[1] + c[6 + i] * NED_NT[2];
        for (i = 0; i < 3; i++)
            assert_near(out[i], body[i], 6.0);
    }
    land(&v);
}

/* The 1-sigma holds on the data it came from: over 200 seeds each of the
 * twelve's errors over its 1-sigma has an RMS of 0.8 to 1.25, for an exact
 * field and for one known only to 150 nT per component (each seed's true
 * field drawn about the one given: its length goes into the scale factors
 * and offsets, its direction is estimated with the fit), full coverage
 * and an aircraft's. (Taken as noise, the field's error left the scale
 * factors 5 to 7 sigma off; added on top of that, it over-covered 1.7
 * times.) */
static void test_mounting_sigma_holds(void **state)
{
    int aircraft, uncertain;
    fluxcal_params truth;
    double t[9];
    (void)state;
    fluxcal_params_paper_table1(&truth);
    fluxcal_params_to_vector(&truth, t);
    for (aircraft = 0; aircraft < 2; aircraft++)
        for (uncertain = 0; uncertain < 2; uncertain++) {
            double sum[12] = {0.0};
            unsigned long seed;
            int i;
            for (seed = 1; seed <= 200; seed++) {
                scenario_rng draw;
                double true_ned[3], e[9];
                vehicle v;
                fluxcal_calibrate_result r;
                scenario_rng_seed(&draw, 1000 + seed);
                for (i = 0; i < 3; i++)
                    true_ned[i] = NED_NT[i] + (uncertain ? 150.0 * scenario_gaussian(&draw) : 0.0);
                v = fly(seed, 300, aircraft, true_ned);
                assert_status(fit_vehicle(&v, NED_NT, uncertain ? 150.0 : 0.0, &r), FLUXCAL_OK);
                fluxcal_params_to_vector(&r.params, e);
                for (i = 0; i < 9; i++)
                    sum[i] += (e[i] - t[i]) * (e[i] - t[i]) / r.covariance[10 * i];
                for (i = 0; i < 3; i++) {
                    double z = (r.calibration.rotation_rad[i] - MOUNT_RAD[i]) /
                               r.calibration.rotation_stddev_rad[i];
                    sum[9 + i] += z * z;
                }
                land(&v);
            }
            for (i = 0; i < 12; i++) {
                double rms = sqrt(sum[i] / 200.0);
                if (!(rms >= 0.8 && rms <= 1.25))
                    fail_msg("aircraft %d, field uncertain %d: RMS z of %s %.3f", aircraft,
                             uncertain, i < 9 ? fluxcal_param_name(i) : "a mounting angle", rms);
            }
        }
}

/* The joint model's Cramer-Rao bound, written here from the model alone:
 * B2 = A K (R b_body + b + eps), eps ~ N(0, I) nT per axis, so the readings'
 * covariance is (A K)(A K)^T and the Fisher information of the twelve
 * (x order, then roll, pitch, yaw of R) is sum_k J_k^T [(A K)(A K)^T]^-1
 * J_k, J_k the mean reading's derivative (central differences at the
 * truth). The dependence of that covariance on the scale factors adds
 * n tr(...) / 2, of relative size 1e-9: left out. */
static void joint_bound(const vehicle *v, const double true_ned[3], double bound[12])
{
    double info[144] = {0.0}, inv[144], x0[12], w[9], ak[9];
    fluxcal_params truth;
    size_t k;
    int i, j, m, a;
    fluxcal_params_paper_table1(&truth);
    fluxcal_params_to_vector(&truth, x0);
    memcpy(x0 + 9, MOUNT_RAD, sizeof MOUNT_RAD);
    {
        /* (A K)(A K)^T's inverse: the columns of A K are the readings of unit fields less the
         * zero field's */
        fluxcal_params nob = truth;
        double aat[9];
        nob.bias_nT[0] = nob.bias_nT[1] = nob.bias_nT[2] = 0.0;
        for (j = 0; j < 3; j++) {
            double e[3] = {0.0, 0.0, 0.0}, col[3];
            e[j] = 1.0;
            fluxcal_forward(&nob, e, col);
            for (i = 0; i < 3; i++)
                ak[3 * i + j] = col[i];
        }
        for (i = 0; i < 3; i++)
            for (j = 0; j < 3; j++) {
                aat[3 * i + j] = 0.0;
                for (m = 0; m < 3; m++)
                    aat[3 * i + j] += ak[3 * i + m] * ak[3 * j + m];
            }
        {
            double det = aat[0] * (aat[4] * aat[8] - aat[5] * aat[7]) -
                         aat[1] * (aat[3] * aat[8] - aat[5] * aat[6]) +
                         aat[2] * (aat[3] * aat[7] - aat[4] * aat[6]);
            for (i = 0; i < 3; i++)
                for (j = 0; j < 3; j++) {
                    int r0 = (j + 1) % 3, r1 = (j + 2) % 3, c0 = (i + 1) % 3, c1 = (i + 2) % 3;
                    w[3 * i + j] = (aat[3 * r0 + c0] * aat[3 * r1 + c1] -
                                    aat[3 * r0 + c1] * aat[3 * r1 + c0]) /
                                   det;
                }
        }
    }
    for (k = 0; k < v->n; k++) {
        double body[3], qc[4], jac[36];
        qc[0] = v->q[4 * k];
        for (i = 1; i < 4; i++)
            qc[i] = -v->q[4 * k + i];
        fluxcal_rotate_by_quaternions(1, qc, true_ned, body);
        for (j = 0; j < 12; j++) {
            double xs[2][12], mean[2][3], h = j < 3 ? 1e-3 : 1e-7;
            for (a = 0; a < 2; a++) {
                fluxcal_params p;
                double r[9], seen[3];
                memcpy(xs[a], x0, sizeof x0);
                xs[a][j] += a == 0 ? h : -h;
                fluxcal_params_from_vector(&p, xs[a]);
                scenario_rotation(xs[a] + 9, r);
                for (i = 0; i < 3; i++)
                    seen[i] = r[3 * i] * body[0] + r[3 * i + 1] * body[1] + r[3 * i + 2] * body[2];
                fluxcal_forward(&p, seen, mean[a]);
            }
            for (i = 0; i < 3; i++)
                jac[12 * i + j] = (mean[0][i] - mean[1][i]) / (2.0 * h);
        }
        for (i = 0; i < 12; i++)
            for (j = 0; j < 12; j++)
                for (m = 0; m < 3; m++)
                    for (a = 0; a < 3; a++)
                        info[12 * i + j] += jac[12 * m + i] * w[3 * m + a] * jac[12 * a + j];
    }
    /* the inverse by Gauss-Jordan (12 x 12, well conditioned in these units) */
    for (i = 0; i < 144; i++)
        inv[i] = i % 13 == 0 ? 1.0 : 0.0;
    for (i = 0; i < 12; i++) {
        double pivot = info[13 * i];
        for (j = 0; j < 12; j++) {
            info[12 * i + j] /= pivot;
            inv[12 * i + j] /= pivot;
        }
        for (m = 0; m < 12; m++) {
            double f = info[12 * m + i];
            if (m == i)
                continue;
            for (j = 0; j < 12; j++) {
                info[12 * m + j] -= f * info[12 * i + j];
                inv[12 * m + j] -= f * inv[12 * i + j];
            }
        }
    }
    for (i = 0; i < 12; i++)
        bound[i] = sqrt(inv[13 * i]);
}

/* The joint fit is at that bound: over 100 seeds of 300 readings (any
 * attitude, exact field) each of the twelve's error over the bound's
 * 1-sigma has an RMS of 0.8 to 1.25, and the 1-sigma the fit states is the
 * bound's to 10 % (its noise is estimated). */
static void test_attitude_at_the_bound(void **state)
{
    double sum[12] = {0.0}, worst_ratio = 1.0, low = HUGE_VAL, high = 0.0;
    fluxcal_params truth;
    double t[12];
    unsigned long seed;
    int i;
    (void)state;
    fluxcal_params_paper_table1(&truth);
    fluxcal_params_to_vector(&truth, t);
    memcpy(t + 9, MOUNT_RAD, sizeof MOUNT_RAD);
    for (seed = 1; seed <= 100; seed++) {
        vehicle v = fly(500 + seed, 300, 0, NED_NT);
        fluxcal_calibrate_result r;
        double bound[12], e[12], stated[12];
        joint_bound(&v, NED_NT, bound);
        assert_status(fit_vehicle(&v, NED_NT, 0.0, &r), FLUXCAL_OK);
        fluxcal_params_to_vector(&r.params, e);
        memcpy(e + 9, r.calibration.rotation_rad, sizeof r.calibration.rotation_rad);
        memcpy(stated, r.stddev, 9 * sizeof(double));
        memcpy(stated + 9, r.calibration.rotation_stddev_rad, 3 * sizeof(double));
        for (i = 0; i < 12; i++) {
            double ratio = stated[i] / bound[i];
            sum[i] += (e[i] - t[i]) * (e[i] - t[i]) / (bound[i] * bound[i]);
            if (fabs(ratio - 1.0) > fabs(worst_ratio - 1.0))
                worst_ratio = ratio;
        }
        land(&v);
    }
    for (i = 0; i < 12; i++) {
        double rms = sqrt(sum[i] / 100.0);
        low = fmin(low, rms);
        high = fmax(high, rms);
        if (!(rms >= 0.8 && rms <= 1.25))
            fail_msg("%s: RMS error over the Cramer-Rao bound %.3f",
                     i < 9 ? fluxcal_param_name(i) : "a mounting angle", rms);
    }
    print_message("joint fit: RMS error over the bound %.3f to %.3f; stated 1-sigma over the "
                  "bound, farthest from 1: %.3f\n",
                  low, high, worst_ratio);
    assert_true(fabs(worst_ratio - 1.0) < 0.1);
}

/* What cannot be had is refused, and named by the status. */
static void test_attitude_refusals(void **state)
{
    vehicle v = fly(3, 100, 0, NED_NT);
    fluxcal_calibrate_result r;
    fluxcal_calibrate_options o;
    const double none[3] = {0.0, 0.0, 0.0};
    double ws_small[64];
    (void)state;
    /* no field to rotate */
    assert_status(fit_vehicle(&v, none, 0.0, &r), FLUXCAL_ERR_NO_FIELD);
    /* a quaternion that is not a rotation */
    v.q[4 * 17] *= 1.01;
    assert_status(fit_vehicle(&v, NED_NT, 0.0, &r), FLUXCAL_ERR_INVALID_ARGUMENT);
    v.q[4 * 17] /= 1.01;
    v.q[4 * 18 + 2] = NAN;
    assert_status(fit_vehicle(&v, NED_NT, 0.0, &r), FLUXCAL_ERR_NONFINITE);
    v.q[4 * 18 + 2] = 0.0;
    /* with another reference, the filter or a reduced model */
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.attitude_q = v.q;
    memcpy(o.field_ned_nT, NED_NT, sizeof o.field_ned_nT);
    o.method = FLUXCAL_METHOD_EKF;
    assert_status(calibrate_with(&o, v.n, v.raw, NULL, &r), FLUXCAL_ERR_INVALID_ARGUMENT);
    o.method = FLUXCAL_METHOD_BATCH;
    o.model = FLUXCAL_MODEL_DIAGONAL;
    assert_status(calibrate_with(&o, v.n, v.raw, NULL, &r), FLUXCAL_ERR_INVALID_ARGUMENT);
    o.model = FLUXCAL_MODEL_FULL;
    o.reference_vectors_nT = v.raw;
    assert_status(calibrate_with(&o, v.n, v.raw, NULL, &r), FLUXCAL_ERR_INVALID_ARGUMENT);
    o.reference_vectors_nT = NULL;
    /* a per-reading NED field without an attitude is no reference */
    o.attitude_q = NULL;
    o.field_ned_per_reading_nT = v.raw;
    assert_status(calibrate_with(&o, v.n, v.raw, NULL, &r), FLUXCAL_ERR_INVALID_ARGUMENT);
    /* the body-frame references need the workspace's readings part */
    o.attitude_q = v.q;
    o.field_ned_per_reading_nT = NULL;
    fluxcal_calibrate_result_init(&r, FLUXCAL_CALIBRATE_RESULT_VERSION);
    assert_status(fluxcal_calibrate(&o, v.n, v.raw, NULL, ws_small, sizeof ws_small, &r),
                  FLUXCAL_ERR_WORKSPACE_TOO_SMALL);
    land(&v);
}

/* Euler angles to quaternions: the identity, a quarter turn about each
 * axis, and the Z-Y-X order (yaw then pitch then roll). */
static void test_quaternion_from_euler(void **state)
{
    double q[4];
    const double h = sqrt(0.5);
    (void)state;
    assert_status(fluxcal_quaternion_from_euler(0.0, 0.0, 0.0, q), FLUXCAL_OK);
    assert_near(q[0], 1.0, 1e-15);
    assert_status(fluxcal_quaternion_from_euler(PI / 2, 0.0, 0.0, q), FLUXCAL_OK);
    assert_near(q[0], h, 1e-15);
    assert_near(q[1], h, 1e-15);
    assert_status(fluxcal_quaternion_from_euler(0.0, PI / 2, 0.0, q), FLUXCAL_OK);
    assert_near(q[2], h, 1e-15);
    assert_status(fluxcal_quaternion_from_euler(0.0, 0.0, PI / 2, q), FLUXCAL_OK);
    assert_near(q[3], h, 1e-15);
    /* yaw 90 then pitch 90: q = qz(90) qy(90) */
    assert_status(fluxcal_quaternion_from_euler(0.0, PI / 2, PI / 2, q), FLUXCAL_OK);
    assert_near(q[0], 0.5, 1e-15);
    assert_near(q[1], -0.5, 1e-15);
    assert_near(q[2], 0.5, 1e-15);
    assert_near(q[3], 0.5, 1e-15);
    assert_status(fluxcal_quaternion_from_euler(NAN, 0.0, 0.0, q), FLUXCAL_ERR_NONFINITE);
    /* and back from the rotation matrix, for attitudes all round */
    {
        double rpy[3], r[9], back[4], deg[3] = {170.0, -80.0, 350.0};
        int i, k;
        for (k = 0; k < 50; k++) {
            rpy[0] = (-180.0 + 7.3 * k) * DEG;
            rpy[1] = (-89.0 + 3.6 * k) * DEG;
            rpy[2] = (5.0 + 7.1 * k) * DEG;
            scenario_rotation(rpy, r);
            assert_status(fluxcal_quaternion_from_euler(rpy[0], rpy[1], rpy[2], q), FLUXCAL_OK);
            assert_status(fluxcal_quaternion_from_rotation(r, back), FLUXCAL_OK);
            if (q[0] < 0.0)
                for (i = 0; i < 4; i++)
                    q[i] = -q[i];
            for (i = 0; i < 4; i++)
                assert_near(back[i], q[i], 1e-12);
        }
        assert_status(fluxcal_quaternions_from_euler_deg(1, deg, q), FLUXCAL_OK);
        assert_status(fluxcal_quaternion_from_euler(170.0 * DEG, -80.0 * DEG, 350.0 * DEG, back),
                      FLUXCAL_OK);
        for (i = 0; i < 4; i++)
            assert_near(q[i], back[i], 1e-15);
        /* turning by a quaternion is its matrix's product */
        {
            double v[3] = {17000.0, -1200.0, 46000.0}, turned[3];
            const double rpy2[3] = {0.3, -0.2, 2.5};
            scenario_rotation(rpy2, r);
            assert_status(fluxcal_quaternion_from_euler(rpy2[0], rpy2[1], rpy2[2], q), FLUXCAL_OK);
            assert_status(fluxcal_rotate_by_quaternions(1, q, v, turned), FLUXCAL_OK);
            for (i = 0; i < 3; i++)
                assert_near(turned[i], r[3 * i] * v[0] + r[3 * i + 1] * v[1] + r[3 * i + 2] * v[2],
                            1e-9);
            q[0] *= 1.001;
            assert_status(fluxcal_rotate_by_quaternions(1, q, v, turned),
                          FLUXCAL_ERR_INVALID_ARGUMENT);
        }
        deg[1] = 91.0;
        assert_status(fluxcal_quaternions_from_euler_deg(1, deg, q), FLUXCAL_ERR_INVALID_ARGUMENT);
        deg[1] = NAN;
        assert_status(fluxcal_quaternions_from_euler_deg(1, deg, q), FLUXCAL_ERR_NONFINITE);
    }
    assert_status(fluxcal_quaternion_from_euler(0.0, 0.0, 0.0, NULL), FLUXCAL_ERR_INVALID_ARGUMENT);
}

/* Spikes are set aside and listed by their place, the field known only to
 * its 1-sigma too (its steps must not leave the references moved). */
static void test_spikes_listed(void **state)
{
    double ned[3];
    vehicle v;
    fluxcal_calibrate_result r;
    fluxcal_calibrate_options o;
    size_t listed[16], k;
    const size_t spikes[3] = {17, 140, 333};
    (void)state;
    memcpy(ned, NED_NT, sizeof ned);
    ned[1] += 120.0; /* the truth off the field given, across it */
    v = fly(8, 400, 1, ned);
    for (k = 0; k < 3; k++)
        v.raw[3 * spikes[k] + k] += 800.0;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.attitude_q = v.q;
    memcpy(o.field_ned_nT, NED_NT, sizeof o.field_ned_nT);
    o.field_sigma_nT = 150.0;
    o.outlier_indices = listed;
    o.outlier_capacity = 16;
    assert_status(calibrate_with(&o, v.n, v.raw, NULL, &r), FLUXCAL_OK);
    assert_int_equal(r.calibration.outliers_count, 3);
    for (k = 0; k < 3; k++)
        assert_int_equal(listed[k], spikes[k]);
    for (k = 0; k < 3; k++)
        assert_near(r.calibration.rotation_rad[k], MOUNT_RAD[k],
                    4.0 * r.calibration.rotation_stddev_rad[k]);
    land(&v);
}

/* A simulated aircraft's run (the core simulator, options version 3). */
typedef struct flight {
    size_t n;
    double *raw, *q, *t, *ned;
} flight;

static flight fly_at(unsigned long seed, size_t n, double lag_s, double rate_hz)
{
    fluxcal_sim_options so;
    fluxcal_sim_columns c;
    flight f;
    int i;
    fluxcal_sim_options_init(&so, FLUXCAL_SIM_OPTIONS_VERSION);
    so.vehicle = FLUXCAL_SIM_AIRCRAFT;
    so.count = n;
    so.seed = seed;
    so.lag_s = lag_s;
    so.rate_hz = rate_hz;
    for (i = 0; i < 3; i++)
        so.mount_rad[i] = MOUNT_RAD[i];
    f.n = n;
    f.raw = malloc(3 * n * sizeof(double));
    f.q = malloc(4 * n * sizeof(double));
    f.t = malloc(n * sizeof(double));
    f.ned = malloc(3 * n * sizeof(double));
    assert_true(f.raw && f.q && f.t && f.ned);
    fluxcal_sim_columns_init(&c, FLUXCAL_SIM_COLUMNS_VERSION);
    c.raw_nT = f.raw;
    c.attitude_q = f.q;
    c.t_s = f.t;
    c.field_ned_nT = f.ned;
    assert_int_equal(scenario_flight(&so, &c), 0);
    return f;
}

static flight fly_sim(unsigned long seed, size_t n, double lag_s)
{
    return fly_at(seed, n, lag_s, 10.0);
}

static void land_flight(flight *f)
{
    free(f->raw);
    free(f->q);
    free(f->t);
    free(f->ned);
}

static int fit_flight(const flight *f, int estimate, double lag, fluxcal_calibrate_result *r)
{
    fluxcal_calibrate_options o;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.attitude_q = f->q;
    o.times_s = f->t;
    memcpy(o.field_ned_nT, f->ned, sizeof o.field_ned_nT);
    o.estimate_lag = estimate;
    o.lag_s = lag;
    return calibrate_with(&o, f->n, f->raw, NULL, r);
}

/* The attitude between its samples: cubic, so a smooth flight's attitude
 * half-way between two readings is its own to 1e-6 of a radian; times out
 * of the recording or not increasing are refused. */
static void test_attitudes_between_samples(void **state)
{
    /* the same flight sampled twice as often is the truth between samples
     * (a seed draws the flight's phases alike at any rate) */
    flight f = fly_sim(3, 400, 0.0), half = fly_at(3, 800, 0.0, 20.0);
    double *at = malloc(399 * sizeof(double)), *q = malloc(4 * 399 * sizeof(double));
    double worst = 0.0, bad[2] = {0.0, 0.0};
    size_t k;
    (void)state;
    assert_true(at && q);
    for (k = 0; k < 399; k++)
        at[k] = half.t[2 * k + 1];
    assert_status(fluxcal_attitudes_at(400, f.t, f.q, 399, at, q), FLUXCAL_OK);
    for (k = 1; k < 398; k++) { /* (the end intervals are linear) */
        double dot =
            fabs(q[4 * k] * half.q[4 * (2 * k + 1)] + q[4 * k + 1] * half.q[4 * (2 * k + 1) + 1] +
                 q[4 * k + 2] * half.q[4 * (2 * k + 1) + 2] +
                 q[4 * k + 3] * half.q[4 * (2 * k + 1) + 3]);
        worst = fmax(worst, 2.0 * acos(fmin(dot, 1.0)));
    }
    print_message("cubic attitude between samples: within %.3g rad\n", worst);
    assert_true(worst < 1e-6);
    bad[0] = f.t[399] + 0.01;
    assert_status(fluxcal_attitudes_at(400, f.t, f.q, 1, bad, q), FLUXCAL_ERR_INVALID_ARGUMENT);
    f.t[5] = f.t[4];
    assert_status(fluxcal_attitudes_at(400, f.t, f.q, 1, at, q), FLUXCAL_ERR_INVALID_ARGUMENT);
    bad[1] = NAN;
    f.t[5] = 0.5;
    assert_status(fluxcal_attitudes_at(400, f.t, f.q, 1, bad + 1, q), FLUXCAL_ERR_NONFINITE);
    free(at);
    free(q);
    land_flight(&f);
    land_flight(&half);
}

/* A flight's readings with their times against an attitude log. */
static void log_options(fluxcal_calibrate_options *o, const flight *f, size_t entries,
                        const double *log_t, const double *log_q)
{
    fluxcal_calibrate_options_init(o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o->times_s = f->t;
    memcpy(o->field_ned_nT, f->ned, sizeof o->field_ned_nT);
    o->attitude_log_count = entries;
    o->attitude_log_t_s = log_t;
    o->attitude_log_q = log_q;
}

/* The attitude from a log of its own: an INS logging at half the readings'
 * rate on a clock 1000 s ahead, over the middle of the flight only, and
 * with a gap. The readings outside it or in the gap are left out and
 * said; the mounting is the one the readings' own attitudes give; a log
 * that does not overlap the readings is refused with both spans in the
 * record (test_file words it); bad logs are refused. */
static void test_attitude_log(void **state)
{
    flight f = fly_sim(11, 2000, 0.0);
    const size_t first = 100, entries = 900; /* readings 100, 102, ... 1898 */
    double *log_t = malloc(entries * sizeof(double)), *log_q = malloc(4 * entries * sizeof(double));
    fluxcal_calibrate_options o;
    fluxcal_calibrate_result r, own;
    size_t k, dropped;
    int i;
    (void)state;
    assert_true(log_t && log_q);
    for (k = 0; k < entries; k++) {
        /* a gap of 3 s (readings 1000 to 1030) */
        size_t at = first + 2 * k + (k >= 450 ? 30 : 0);
        if (at >= f.n)
            at = f.n - 1;
        log_t[k] = f.t[at] + 1000.0;
        memcpy(log_q + 4 * k, f.q + 4 * at, 4 * sizeof(double));
    }
    log_options(&o, &f, entries, log_t, log_q);
    o.attitude_log_offset_s = -1000.0;
    o.attitude_log_name = "ins.csv";
    assert_status(calibrate_with(&o, f.n, f.raw, NULL, &r), FLUXCAL_OK);
    assert_int_equal(r.calibration.reference, FLUXCAL_REFERENCE_ATTITUDE);
    assert_true(r.calibration.attitude_log.used);
    assert_string_equal(r.calibration.attitude_log.file, "ins.csv");
    assert_int_equal(r.calibration.attitude_log.entries, entries);
    dropped = r.calibration.attitude_log.dropped;
    /* outside (about 100 before, 100 after) and in the gap (about 30) */
    assert_true(dropped > 200 && dropped < 260);
    assert_int_equal(r.samples + dropped, f.n);
    assert_true(r.warnings & FLUXCAL_WARN_ATTITUDE_GAPS);
    assert_near(r.calibration.attitude_log.log_first_s, f.t[first], 1e-9);
    /* the corrected field into NED by the log: the field itself where the
     * log covers a reading, NaN where it does not */
    {
        double *body = malloc(3 * f.n * sizeof(double)), *ned = malloc(3 * f.n * sizeof(double));
        double *on_log_clock = malloc(f.n * sizeof(double)), sum = 0.0;
        size_t covered = 0;
        assert_true(body && ned && on_log_clock);
        /* (the readings' times on the log's, as the fit took them) */
        for (k = 0; k < f.n; k++)
            on_log_clock[k] = f.t[k] - -1000.0;
        assert_status(fluxcal_calibration_correct_n(&r.calibration, f.n, f.raw, NULL, body),
                      FLUXCAL_OK);
        assert_status(fluxcal_calibration_to_ned(&r.calibration, f.n, body, on_log_clock, entries,
                                                 log_t, log_q, 1.0, ned),
                      FLUXCAL_OK);
        for (k = 0; k < f.n; k++) {
            if (isnan(ned[3 * k]))
                continue;
            covered++;
            for (i = 0; i < 3; i++)
                sum += (ned[3 * k + i] - f.ned[i]) * (ned[3 * k + i] - f.ned[i]);
        }
        assert_int_equal(covered, r.samples);
        assert_true(sqrt(sum / (3.0 * (double)covered)) < 2.0);
        assert_true(isnan(ned[0]) && isnan(ned[3 * 1010]));
        /* per reading, no times: the readings' own attitudes */
        assert_status(fluxcal_calibration_to_ned(&r.calibration, f.n, body, NULL, f.n, NULL, f.q,
                                                 HUGE_VAL, ned),
                      FLUXCAL_OK);
        assert_near(ned[0], f.ned[0], 10.0);
        /* only an attitude-aided record turns into NED */
        r.calibration.reference = FLUXCAL_REFERENCE_VECTOR;
        assert_status(fluxcal_calibration_to_ned(&r.calibration, f.n, body, NULL, f.n, NULL, f.q,
                                                 HUGE_VAL, ned),
                      FLUXCAL_ERR_INVALID_ARGUMENT);
        free(body);
        free(ned);
        free(on_log_clock);
    }
    /* the same mounting as from the readings' own attitudes, within both 1-sigmas */
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.attitude_q = f.q;
    memcpy(o.field_ned_nT, f.ned, sizeof o.field_ned_nT);
    assert_status(calibrate_with(&o, f.n, f.raw, NULL, &own), FLUXCAL_OK);
    assert_false(own.calibration.attitude_log.used);
    for (i = 0; i < 3; i++) {
        assert_near(r.calibration.rotation_rad[i], MOUNT_RAD[i],
                    4.0 * r.calibration.rotation_stddev_rad[i]);
        assert_near(r.calibration.rotation_rad[i], own.calibration.rotation_rad[i],
                    4.0 * r.calibration.rotation_stddev_rad[i]);
    }
    /* no overlap: refused, both spans named */
    log_options(&o, &f, entries, log_t, log_q);
    assert_status(calibrate_with(&o, f.n, f.raw, NULL, &r), FLUXCAL_ERR_TOO_FEW_SAMPLES);
    assert_int_equal(r.calibration.attitude_log.dropped, f.n);
    assert_true(r.calibration.attitude_log.log_first_s > r.calibration.attitude_log.last_s);
    /* bad logs */
    o.attitude_log_offset_s = -1000.0;
    log_q[4 * 10] = 0.5;
    assert_status(calibrate_with(&o, f.n, f.raw, NULL, &r), FLUXCAL_ERR_INVALID_ARGUMENT);
    memcpy(log_q + 40, f.q + 4 * (first + 20), 4 * sizeof(double));
    log_t[11] = log_t[10];
    assert_status(calibrate_with(&o, f.n, f.raw, NULL, &r), FLUXCAL_ERR_INVALID_ARGUMENT);
    log_t[11] = NAN;
    assert_status(calibrate_with(&o, f.n, f.raw, NULL, &r), FLUXCAL_ERR_NONFINITE);
    o.attitude_q = f.q;
    assert_int_equal(fluxcal_calibrate_options_problem(&o, 0, NULL),
                     FLUXCAL_OPTIONS_ATTITUDE_TWICE);
    o.attitude_q = NULL;
    o.times_s = NULL;
    assert_int_equal(fluxcal_calibrate_options_problem(&o, 0, NULL),
                     FLUXCAL_OPTIONS_ATTITUDE_LOG_TIMES);
    free(log_t);
    free(log_q);
    land_flight(&f);
}

/* The lag is found over an attitude log as over the readings' own: a
 * flight whose readings lag its INS by 0.2 s, the INS logged apart. */
static void test_lag_over_an_attitude_log(void **state)
{
    flight f = fly_sim(13, 1500, 0.2);
    double *log_t = malloc(f.n * sizeof(double));
    fluxcal_calibrate_options o;
    fluxcal_calibrate_result r;
    size_t k;
    (void)state;
    assert_non_null(log_t);
    for (k = 0; k < f.n; k++)
        log_t[k] = f.t[k] + 300.0;
    log_options(&o, &f, f.n, log_t, f.q);
    o.attitude_log_offset_s = -300.0;
    o.estimate_lag = 1;
    assert_status(calibrate_with(&o, f.n, f.raw, NULL, &r), FLUXCAL_OK);
    assert_true(r.calibration.has_lag == 1 && r.calibration.lag_estimated);
    assert_near(r.calibration.lag_s, 0.2, 0.01);
    assert_near(r.calibration.lag_s, 0.2, 4.0 * r.calibration.lag_stddev_s);
    assert_true(r.calibration.attitude_log.used);
    free(log_t);
    land_flight(&f);
}

/* The lag estimated over 20 flights of 1500 readings (10 Hz): to a tenth of
 * a reading's interval every time, its 1-sigma holding (RMS z of the lag and
 * of the mounting's yaw, which a lag is most like), and the record keeps
 * it; a lag given is taken as it is. */
static void test_lag_recovered(void **state)
{
    enum { FLIGHTS = 20 };
    double lag_z2 = 0.0, yaw_z2 = 0.0, worst = 0.0;
    fluxcal_calibrate_result r;
    int s;
    (void)state;
    for (s = 0; s < FLIGHTS; s++) {
        double truth = 0.05 + 0.02 * s; /* a fraction of a reading to more than three */
        flight f = fly_sim(100 + (unsigned long)s, 1500, truth);
        fluxcal_calibration *c = &r.calibration;
        double z, yaw;
        assert_status(fit_flight(&f, 1, 0.0, &r), FLUXCAL_OK);
        assert_true(c->has_lag && c->lag_estimated);
        assert_true(c->lag_stddev_s > 0.0);
        worst = fmax(worst, fabs(c->lag_s - truth));
        z = (c->lag_s - truth) / c->lag_stddev_s;
        lag_z2 += z * z;
        yaw = (c->rotation_rad[2] - MOUNT_RAD[2]) / c->rotation_stddev_rad[2];
        yaw_z2 += yaw * yaw;
        assert_false(c->warnings & FLUXCAL_WARN_LAG);
        land_flight(&f);
    }
    print_message("lag: worst %.3g s, RMS z %.2f; yaw RMS z %.2f\n", worst, sqrt(lag_z2 / FLIGHTS),
                  sqrt(yaw_z2 / FLIGHTS));
    assert_true(worst < 0.01);
    assert_true(sqrt(lag_z2 / FLIGHTS) > 0.5 && sqrt(lag_z2 / FLIGHTS) < 1.6);
    assert_true(sqrt(yaw_z2 / FLIGHTS) > 0.5 && sqrt(yaw_z2 / FLIGHTS) < 1.6);
    {
        flight f = fly_sim(7, 1500, 0.3);
        assert_status(fit_flight(&f, 0, 0.3, &r), FLUXCAL_OK);
        assert_true(r.calibration.has_lag && !r.calibration.lag_estimated);
        assert_near(r.calibration.lag_s, 0.3, 0.0);
        assert_near(r.calibration.rotation_rad[2], MOUNT_RAD[2],
                    5.0 * r.calibration.rotation_stddev_rad[2]);
        land_flight(&f);
    }
}

/* A lag not fitted is warned about (the mounting and the parameters would
 * take it up with a small 1-sigma), and a flight without one is not. */
static void test_unfitted_lag_warned(void **state)
{
    fluxcal_calibrate_result r;
    int s, false_alarms = 0;
    flight lagged = fly_sim(5, 1500, 0.2);
    (void)state;
    assert_status(fit_flight(&lagged, 0, 0.0, &r), FLUXCAL_OK);
    assert_true(r.calibration.warnings & FLUXCAL_WARN_LAG);
    assert_false(r.calibration.has_lag);
    assert_near(r.calibration.lag_s, 0.2, 0.02);
    land_flight(&lagged);
    for (s = 0; s < 20; s++) {
        flight f = fly_sim(200 + (unsigned long)s, 1500, 0.0);
        assert_status(fit_flight(&f, 0, 0.0, &r), FLUXCAL_OK);
        false_alarms += (r.calibration.warnings & FLUXCAL_WARN_LAG) != 0;
        land_flight(&f);
    }
    assert_int_equal(false_alarms, 0);
}

/* The accelerometer's alignment to the sensor and the field's dip, from
 * the dot-product constraint, over 20 aircraft and 20 tumbling runs of 1500
 * readings at rest: each angle's 1-sigma holds (RMS z), the dip is the
 * field's; gravity that never changes direction is refused. */
static void test_accelerometer_alignment(void **state)
{
    static const double accel_mount[3] = {0.5 * DEG, -0.3 * DEG, 1.0 * DEG};
    double z2[2][4] = {{0.0}}, mount[4], accel_q[4], rm[9], ra[9], truth[9], rpy[3];
    double unit[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, column[9];
    fluxcal_calibrate_result r;
    int v, s, i, j, k;
    (void)state;
    /* the magnetometer's frame from the accelerometer's: R_mount R_accel^T */
    fluxcal_quaternion_from_euler(MOUNT_RAD[0], MOUNT_RAD[1], MOUNT_RAD[2], mount);
    fluxcal_quaternion_from_euler(accel_mount[0], accel_mount[1], accel_mount[2], accel_q);
    for (i = 0; i < 3; i++)
        fluxcal_rotate_by_quaternions(1, mount, unit + 3 * i, column + 3 * i);
    for (i = 0; i < 9; i++)
        rm[i] = column[3 * (i % 3) + i / 3];
    for (i = 0; i < 3; i++)
        fluxcal_rotate_by_quaternions(1, accel_q, unit + 3 * i, column + 3 * i);
    for (i = 0; i < 9; i++)
        ra[i] = column[3 * (i % 3) + i / 3];
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            truth[3 * i + j] = 0.0;
            for (k = 0; k < 3; k++)
                truth[3 * i + j] += rm[3 * i + k] * ra[3 * j + k];
        }
    rpy[0] = atan2(truth[7], truth[8]);
    rpy[1] = asin(-truth[6]);
    rpy[2] = atan2(truth[3], truth[0]);
    for (v = 0; v < 2; v++)
        for (s = 0; s < 20; s++) {
            fluxcal_sim_options so;
            fluxcal_sim_columns c;
            fluxcal_calibrate_options o;
            size_t n = 1500;
            double *raw = malloc(3 * n * sizeof(double)), *accel = malloc(3 * n * sizeof(double));
            assert_true(raw && accel);
            fluxcal_sim_options_init(&so, FLUXCAL_SIM_OPTIONS_VERSION);
            so.vehicle = v == 0 ? FLUXCAL_SIM_AIRCRAFT : FLUXCAL_SIM_TUMBLE;
            so.count = n;
            so.seed = 300 + (unsigned long)s;
            for (i = 0; i < 3; i++) {
                so.mount_rad[i] = MOUNT_RAD[i];
                so.accel_mount_rad[i] = accel_mount[i];
            }
            fluxcal_sim_columns_init(&c, FLUXCAL_SIM_COLUMNS_VERSION);
            c.raw_nT = raw;
            c.accel_m_s2 = accel;
            assert_int_equal(scenario_flight(&so, &c), 0);
            fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
            o.field_nT = 50000.0;
            o.accel = accel;
            assert_status(calibrate_with(&o, n, raw, NULL, &r), FLUXCAL_OK);
            assert_int_equal(r.calibration.accel_status, 1);
            for (i = 0; i < 3; i++) {
                double zi = (r.calibration.accel_rotation_rad[i] - rpy[i]) /
                            r.calibration.accel_rotation_stddev_rad[i];
                z2[v][i] += zi * zi;
            }
            z2[v][3] += pow((r.calibration.dip_rad - 60.0 * DEG) / r.calibration.dip_stddev_rad, 2);
            if (s == 0 && v == 0) {
                /* gravity in one direction only (a level bench) */
                for (k = 0; k < (int)n; k++)
                    accel[3 * k] = accel[3 * k + 1] = 0.0, accel[3 * k + 2] = 9.8;
                assert_status(calibrate_with(&o, n, raw, NULL, &r), FLUXCAL_ERR_UNOBSERVABLE);
                assert_int_equal(r.calibration.accel_status, -1);
                assert_true(r.calibration.accel_span_rad < 1e-6);
            }
            free(raw);
            free(accel);
        }
    for (v = 0; v < 2; v++) {
        print_message("%s: accelerometer roll, pitch, yaw, dip RMS z %.2f %.2f %.2f %.2f\n",
                      v == 0 ? "aircraft" : "tumble", sqrt(z2[v][0] / 20), sqrt(z2[v][1] / 20),
                      sqrt(z2[v][2] / 20), sqrt(z2[v][3] / 20));
        for (i = 0; i < 4; i++)
            assert_true(sqrt(z2[v][i] / 20) > 0.5 && sqrt(z2[v][i] / 20) < 1.6);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_quaternion_from_euler),
        cmocka_unit_test(test_mounting_recovered),
        cmocka_unit_test(test_mounting_sigma_holds),
        cmocka_unit_test(test_attitude_at_the_bound),
        cmocka_unit_test(test_attitude_refusals),
        cmocka_unit_test(test_spikes_listed),
        cmocka_unit_test(test_attitudes_between_samples),
        cmocka_unit_test(test_attitude_log),
        cmocka_unit_test(test_lag_over_an_attitude_log),
        cmocka_unit_test(test_lag_recovered),
        cmocka_unit_test(test_unfitted_lag_warned),
        cmocka_unit_test(test_accelerometer_alignment),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
