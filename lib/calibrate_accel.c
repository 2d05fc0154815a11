/* SPDX-License-Identifier: GPL-3.0-or-later */
/* An accelerometer beside the magnetometer: at rest its readings point
 * along the vertical, and the angle between the vertical and the field is
 * the same in every attitude. The rotation between the two sensors' axes
 * and the field's dip follow from that dot-product constraint (X. Li and
 * Z. Li, Meas. Sci. Technol. 23 (2012) 105105; docs/attitude.md): a total
 * least-squares start, then Gauss-Newton on the rotation and the cosine,
 * readings beyond five robust sigmas set aside. */
#include "calibrate_stages.h"

#define PI 3.14159265358979323846
#define AT_REST 0.02      /* |a| within this of the median: not moving */
#define REJECT_SIGMAS 5.0 /* a residual beyond this many robust sigmas is set aside */
#define STEPS 20
#define UNDETERMINED_RAD 0.1 /* a rotation angle's 1-sigma beyond this is not determined */

static void unit(const double *v, double out[3])
{
    double n = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    int i;
    for (i = 0; i < 3; i++)
        out[i] = v[i] / n;
}

/* r v */
static void turn(const double r[9], const double v[3], double out[3])
{
    int i;
    for (i = 0; i < 3; i++)
        out[i] = r[3 * i] * v[0] + r[3 * i + 1] * v[1] + r[3 * i + 2] * v[2];
}

/* r exp([t]x) */
static void turn_by(const double r[9], const double t[3], double out[9])
{
    double e[9];
    int i, j, m;
    fluxcal_rotation_exp(t, e);
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            out[3 * i + j] = 0.0;
            for (m = 0; m < 3; m++)
                out[3 * i + j] += r[3 * i + m] * e[3 * m + j];
        }
}

/* The readings at rest, as unit vectors: the corrected field's and the
 * accelerometer's, into the workspace's part past the fit's; their count. */
static size_t at_rest(const calibrate_job *job, const fluxcal_calibrate_result *r, double *m_hat,
                      double *a_hat, int *rc)
{
    const double *accel = job->o->accel;
    double low = HUGE_VAL, high = 0.0, median;
    size_t k, kept = 0, step;
    *rc = FLUXCAL_OK;
    for (k = 0; k < job->n; k++) {
        const double *a = accel + 3 * (job->kept_index != NULL ? job->kept_index[k] : k);
        double size = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        if (!isfinite(size)) {
            *rc = FLUXCAL_ERR_NONFINITE;
            return 0;
        }
        low = fmin(low, size);
        high = fmax(high, size);
    }
    /* the median size, by bisection on a count (fixed memory) */
    for (step = 0; step < 64; step++) {
        double mid = 0.5 * (low + high);
        size_t below = 0;
        for (k = 0; k < job->n; k++) {
            const double *a = accel + 3 * (job->kept_index != NULL ? job->kept_index[k] : k);
            below += sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) <= mid;
        }
        if (2 * below >= job->n)
            high = mid;
        else
            low = mid;
    }
    median = high;
    if (!(median > 0.0))
        return 0;
    for (k = 0; k < job->n; k++) {
        const double *a = accel + 3 * (job->kept_index != NULL ? job->kept_index[k] : k);
        double u[3], size = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        if (!(fabs(size / median - 1.0) <= AT_REST))
            continue;
        fluxcal_correct(&r->params, job->raw + 3 * k, u);
        unit(u, m_hat + 3 * kept);
        unit(a, a_hat + 3 * kept);
        kept++;
    }
    return kept;
}

/* The total least-squares start: m^T R a = c as one homogeneous linear
 * system in R's nine entries and c, its smallest singular direction, R
 * the rotation nearest it. */
static int linear_start(size_t m, const double *m_hat, const double *a_hat, double r[9], double *c)
{
    double normal[100], eval[10], evec[100], scratch[40], h[9], x[10], scale;
    size_t k;
    int i, j;
    memset(normal, 0, sizeof normal);
    for (k = 0; k < m; k++) {
        double phi[10];
        for (i = 0; i < 3; i++)
            for (j = 0; j < 3; j++)
                phi[3 * i + j] = m_hat[3 * k + i] * a_hat[3 * k + j];
        phi[9] = -1.0;
        for (i = 0; i < 10; i++)
            for (j = 0; j < 10; j++)
                normal[10 * i + j] += phi[i] * phi[j];
    }
    if (fluxcal_symmetric_eigen(10, normal, eval, evec, scratch) != 0)
        return FLUXCAL_ERR_NUMERICAL;
    for (i = 0; i < 10; i++)
        x[i] = evec[10 * i + 9];
    scale = sqrt((x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3] + x[4] * x[4] +
                  x[5] * x[5] + x[6] * x[6] + x[7] * x[7] + x[8] * x[8]) /
                 3.0);
    if (!(scale > 0.0))
        return FLUXCAL_ERR_UNOBSERVABLE;
    /* the sign that makes the nine a rotation, not a reflection */
    if (x[0] * (x[4] * x[8] - x[5] * x[7]) - x[1] * (x[3] * x[8] - x[5] * x[6]) +
            x[2] * (x[3] * x[7] - x[4] * x[6]) <
        0.0)
        scale = -scale;
    for (i = 0; i < 9; i++)
        h[i] = x[i] / scale;
    *c = x[9] / scale;
    return fluxcal_nearest_rotation(h, r) == 0 ? FLUXCAL_OK : FLUXCAL_ERR_UNOBSERVABLE;
}

/* Gauss-Newton on the rotation (a turn on the right) and c, over the
 * readings not set aside; the normal matrix at the answer into normal. */
static int refine(size_t m, const double *m_hat, const double *a_hat, const unsigned char *aside,
                  double r[9], double *c, double normal[16])
{
    int step, i, j;
    for (step = 0; step < STEPS; step++) {
        double gradient[4] = {0.0, 0.0, 0.0, 0.0}, delta[4], turned[9];
        size_t k;
        memset(normal, 0, 16 * sizeof *normal);
        for (k = 0; k < m; k++) {
            double ra[3], rtm[3], jac[4], res;
            const double *mk = m_hat + 3 * k, *ak = a_hat + 3 * k;
            if (aside[k])
                continue;
            turn(r, ak, ra);
            res = ra[0] * mk[0] + ra[1] * mk[1] + ra[2] * mk[2] - *c;
            /* d(m . R exp([t]x) a)/dt = a x (R^T m) */
            for (i = 0; i < 3; i++)
                rtm[i] = r[i] * mk[0] + r[3 + i] * mk[1] + r[6 + i] * mk[2];
            jac[0] = ak[1] * rtm[2] - ak[2] * rtm[1];
            jac[1] = ak[2] * rtm[0] - ak[0] * rtm[2];
            jac[2] = ak[0] * rtm[1] - ak[1] * rtm[0];
            jac[3] = -1.0;
            for (i = 0; i < 4; i++) {
                gradient[i] -= jac[i] * res;
                for (j = 0; j < 4; j++)
                    normal[4 * i + j] += jac[i] * jac[j];
            }
        }
        if (fluxcal_scaled_spd(4, normal, 0.0, gradient, delta, NULL) != 0)
            return FLUXCAL_ERR_UNOBSERVABLE;
        turn_by(r, delta, turned);
        memcpy(r, turned, sizeof turned);
        *c += delta[3];
        if (sqrt(delta[0] * delta[0] + delta[1] * delta[1] + delta[2] * delta[2]) < 1e-13)
            break;
    }
    return FLUXCAL_OK;
}

/* The residuals' robust sigma (1.4826 times their median absolute size)
 * and the readings beyond REJECT_SIGMAS of it set aside; how many are. */
static size_t set_aside(size_t m, const double *m_hat, const double *a_hat, const double r[9],
                        double c, unsigned char *aside, double *sigma)
{
    double low = 0.0, high = 2.0, limit;
    size_t k, count = 0, step;
    for (step = 0; step < 64; step++) {
        double mid = 0.5 * (low + high);
        size_t below = 0;
        for (k = 0; k < m; k++) {
            double ra[3];
            turn(r, a_hat + 3 * k, ra);
            below += fabs(ra[0] * m_hat[3 * k] + ra[1] * m_hat[3 * k + 1] +
                          ra[2] * m_hat[3 * k + 2] - c) <= mid;
        }
        if (2 * below >= m)
            high = mid;
        else
            low = mid;
    }
    *sigma = 1.4826 * high;
    limit = REJECT_SIGMAS * fmax(*sigma, 1e-12);
    for (k = 0; k < m; k++) {
        double ra[3];
        turn(r, a_hat + 3 * k, ra);
        aside[k] = fabs(ra[0] * m_hat[3 * k] + ra[1] * m_hat[3 * k + 1] + ra[2] * m_hat[3 * k + 2] -
                        c) > limit;
        count += aside[k];
    }
    return count;
}

size_t calibrate_accel_space_per_reading(void)
{
    return 6 * sizeof(double) + 1;
}

int stage_accel(const calibrate_job *job, fluxcal_calibrate_result *r)
{
    fluxcal_calibration *cal = &r->calibration;
    double *m_hat = (double *)job->accel_space;
    double *a_hat = m_hat + 3 * job->given, rot[9], c, normal[16], inverse[16], sigma, mean[3];
    double widest = 0.0, cost = 0.0, rpy[3], noise;
    unsigned char *aside = (unsigned char *)(a_hat + 3 * job->given);
    size_t m, k, used;
    int rc, i, j, round;
    m = at_rest(job, r, m_hat, a_hat, &rc);
    if (rc != FLUXCAL_OK)
        return rc;
    /* the widest the gravity's directions spread: twice the farthest from their mean */
    mean[0] = mean[1] = mean[2] = 0.0;
    for (k = 0; k < m; k++)
        for (i = 0; i < 3; i++)
            mean[i] += a_hat[3 * k + i];
    if (m > 0)
        unit(mean, mean);
    for (k = 0; k < m; k++) {
        const double *a = a_hat + 3 * k;
        double d = fmax(-1.0, fmin(1.0, a[0] * mean[0] + a[1] * mean[1] + a[2] * mean[2]));
        widest = fmin(PI, fmax(widest, 2.0 * acos(d)));
    }
    cal->accel_span_rad = widest;
    cal->accel_readings = m;
    cal->accel_status = -1;
    if (m < FLUXCAL_FIT_MIN_SAMPLES)
        return FLUXCAL_ERR_UNOBSERVABLE;
    if ((rc = linear_start(m, m_hat, a_hat, rot, &c)) != FLUXCAL_OK)
        return rc;
    memset(aside, 0, m);
    for (round = 0; round < 3; round++) {
        if ((rc = refine(m, m_hat, a_hat, aside, rot, &c, normal)) != FLUXCAL_OK)
            return rc;
        set_aside(m, m_hat, a_hat, rot, c, aside, &sigma);
    }
    if ((rc = refine(m, m_hat, a_hat, aside, rot, &c, normal)) != FLUXCAL_OK)
        return rc;
    for (k = 0, used = 0; k < m; k++) {
        double ra[3], res;
        if (aside[k])
            continue;
        turn(rot, a_hat + 3 * k, ra);
        res = ra[0] * m_hat[3 * k] + ra[1] * m_hat[3 * k + 1] + ra[2] * m_hat[3 * k + 2] - c;
        cost += res * res;
        used++;
    }
    noise = cost / (double)(used > 4 ? used - 4 : 1);
    if (fluxcal_scaled_spd(4, normal, 0.0, NULL, NULL, inverse) != 0)
        return FLUXCAL_ERR_UNOBSERVABLE;
    /* the turn's covariance as roll, pitch, yaw's, by their change per turn */
    {
        double base[3], jac[3][3], euler_cov[9];
        fluxcal_euler_of_rotation(rot, base);
        for (j = 0; j < 3; j++) {
            double t[3] = {0.0, 0.0, 0.0}, moved[9], e[3];
            t[j] = 1e-7;
            turn_by(rot, t, moved);
            fluxcal_euler_of_rotation(moved, e);
            for (i = 0; i < 3; i++) {
                double d = e[i] - base[i];
                d = d > PI ? d - 2.0 * PI : d < -PI ? d + 2.0 * PI : d;
                jac[i][j] = d / 1e-7;
            }
        }
        for (i = 0; i < 3; i++)
            for (j = 0; j < 3; j++) {
                int a, b;
                euler_cov[3 * i + j] = 0.0;
                for (a = 0; a < 3; a++)
                    for (b = 0; b < 3; b++)
                        euler_cov[3 * i + j] += jac[i][a] * inverse[4 * a + b] * jac[j][b] * noise;
            }
        memcpy(rpy, base, sizeof rpy);
        for (i = 0; i < 3; i++)
            cal->accel_rotation_stddev_rad[i] = sqrt(fmax(euler_cov[4 * i], 0.0));
    }
    for (i = 0; i < 3; i++)
        if (!(sqrt(inverse[5 * i] * noise) < UNDETERMINED_RAD))
            return FLUXCAL_ERR_UNOBSERVABLE;
    memcpy(cal->accel_rotation, rot, sizeof rot);
    memcpy(cal->accel_rotation_rad, rpy, sizeof rpy);
    /* up . B = -sin(dip): the accelerometer at rest reads the vertical, up */
    cal->dip_rad = asin(fmax(-1.0, fmin(1.0, -c)));
    cal->dip_stddev_rad = sqrt(inverse[15] * noise) / fmax(sqrt(1.0 - c * c), 1e-12);
    cal->accel_readings = used;
    cal->accel_status = 1;
    return FLUXCAL_OK;
}
