/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "sensor_map.h"

void fluxcal_params_identity(fluxcal_params *params)
{
    int i;
    if (params == NULL)
        return;
    for (i = 0; i < 3; i++) {
        params->bias_nT[i] = 0.0;
        params->scale[i] = 1.0;
        params->nonorth_rad[i] = 0.0;
    }
}

int fluxcal_params_check(const fluxcal_params *params)
{
    int i;
    if (params == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    for (i = 0; i < 3; i++)
        if (!isfinite(params->bias_nT[i]) || !isfinite(params->scale[i]) ||
            !isfinite(params->nonorth_rad[i]))
            return FLUXCAL_ERR_NONFINITE;
    for (i = 0; i < 3; i++) {
        if (!(params->scale[i] > 0.0) || !isfinite(1.0 / params->scale[i]))
            return FLUXCAL_ERR_BAD_PARAMS;
        if (!(fabs(params->nonorth_rad[i]) <= FLUXCAL_MAX_ANGLE_RAD))
            return FLUXCAL_ERR_BAD_PARAMS;
    }
    return FLUXCAL_OK;
}

void fluxcal_params_to_vector(const fluxcal_params *params, double x[9])
{
    int i;
    if (params == NULL || x == NULL)
        return;
    for (i = 0; i < 3; i++) {
        x[i] = params->bias_nT[i];
        x[3 + i] = params->scale[i];
        x[6 + i] = params->nonorth_rad[i];
    }
}

void fluxcal_params_from_vector(fluxcal_params *params, const double x[9])
{
    int i;
    if (params == NULL || x == NULL)
        return;
    for (i = 0; i < 3; i++) {
        params->bias_nT[i] = x[i];
        params->scale[i] = x[3 + i];
        params->nonorth_rad[i] = x[6 + i];
    }
}

static void forward_one(const fluxcal_params *p, const double in[3], double out[3])
{
    double kv0 = p->scale[0] * (in[0] + p->bias_nT[0]);
    double kv1 = p->scale[1] * (in[1] + p->bias_nT[1]);
    double kv2 = p->scale[2] * (in[2] + p->bias_nT[2]);
    out[0] = kv0 + p->nonorth_rad[0] * kv1 + p->nonorth_rad[1] * kv2;
    out[1] = kv1 + p->nonorth_rad[2] * kv2;
    out[2] = kv2;
}

int fluxcal_forward_n(const fluxcal_params *params, size_t n, const double *in, double *out)
{
    size_t k;
    int rc = fluxcal_params_check(params);
    if (rc != FLUXCAL_OK)
        return rc;
    if (n > 0 && (in == NULL || out == NULL))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    for (k = 0; k < n; k++) {
        double v[3];
        v[0] = in[3 * k];
        v[1] = in[3 * k + 1];
        v[2] = in[3 * k + 2];
        forward_one(params, v, out + 3 * k);
    }
    return FLUXCAL_OK;
}

int fluxcal_forward(const fluxcal_params *params, const double true_nT[3], double raw_nT[3])
{
    if (true_nT == NULL || raw_nT == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    return fluxcal_forward_n(params, 1, true_nT, raw_nT);
}

int fluxcal_correct_n(const fluxcal_params *params, size_t n, const double *in, double *out)
{
    sensor_map m;
    size_t k;
    int rc = fluxcal_params_check(params);
    if (rc != FLUXCAL_OK)
        return rc;
    if (n > 0 && (in == NULL || out == NULL))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    sensor_map_from_params(&m, params);
    for (k = 0; k < n; k++) {
        double raw[3], w[3];
        raw[0] = in[3 * k];
        raw[1] = in[3 * k + 1];
        raw[2] = in[3 * k + 2];
        sensor_map_correct(&m, raw, w, out + 3 * k);
    }
    return FLUXCAL_OK;
}

int fluxcal_correct(const fluxcal_params *params, const double raw_nT[3], double true_nT[3])
{
    if (raw_nT == NULL || true_nT == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    return fluxcal_correct_n(params, 1, raw_nT, true_nT);
}

/* (y - c)^T Q (y - c) = c^T Q c - h with c = -Q^-1 g / 2; internal.h. */
int fluxcal_params_from_quadric(const double q[9], const double g[3], double h, double mean_target,
                                const double mean[3], double spread, double x[9])
{
    double l[9], centre[3], qc[3], minv[9], m[9], b[3], z[3], c_raw[3];
    double ctqc, radius_sq, factor;
    fluxcal_params p;
    size_t i, j;
    if (fluxcal_cholesky_lower(3, q, l) != 0)
        return -1;
    /* centre = -Q^-1 g / 2, through the factor: L L^T c = -g / 2 */
    for (i = 0; i < 3; i++)
        b[i] = -0.5 * g[i];
    z[0] = b[0] / l[0];
    z[1] = (b[1] - l[3] * z[0]) / l[4];
    z[2] = (b[2] - l[6] * z[0] - l[7] * z[1]) / l[8];
    centre[2] = z[2] / l[8];
    centre[1] = (z[1] - l[7] * centre[2]) / l[4];
    centre[0] = (z[0] - l[3] * centre[1] - l[6] * centre[2]) / l[0];
    for (i = 0; i < 3; i++)
        qc[i] = q[3 * i] * centre[0] + q[3 * i + 1] * centre[1] + q[3 * i + 2] * centre[2];
    ctqc = centre[0] * qc[0] + centre[1] * qc[1] + centre[2] * qc[2];
    radius_sq = ctqc - h;
    if (!(radius_sq > 0.0))
        return -1;
    factor = sqrt(mean_target / radius_sq);
    /* M = factor L^T; in raw units the same matrix: u = M (B2 - c_raw) */
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++)
            m[i * 3 + j] = factor * l[j * 3 + i];
    /* M^-1 = A K = [[kx, alpha ky, beta kz], [0, ky, gamma kz], [0, 0, kz]] */
    minv[0] = 1.0 / m[0];
    minv[4] = 1.0 / m[4];
    minv[8] = 1.0 / m[8];
    minv[1] = -m[1] * minv[0] * minv[4];
    minv[5] = -m[5] * minv[4] * minv[8];
    minv[2] = (m[1] * m[5] - m[2] * m[4]) * minv[0] * minv[4] * minv[8];
    x[3] = minv[0];
    x[4] = minv[4];
    x[5] = minv[8];
    x[6] = minv[1] / minv[4];
    x[7] = minv[2] / minv[8];
    x[8] = minv[5] / minv[8];
    for (i = 0; i < 3; i++)
        c_raw[i] = mean[i] + spread * centre[i];
    x[0] = m[0] * c_raw[0] + m[1] * c_raw[1] + m[2] * c_raw[2];
    x[1] = m[4] * c_raw[1] + m[5] * c_raw[2];
    x[2] = m[8] * c_raw[2];
    fluxcal_params_from_vector(&p, x);
    return fluxcal_params_check(&p) == FLUXCAL_OK ? 0 : -1;
}

/* c = a b for row-major 3 x 3 matrices (c may not be a or b). */
static void product3(const double a[9], const double b[9], double c[9])
{
    int i, j, k;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            double acc = 0.0;
            for (k = 0; k < 3; k++)
                acc += a[3 * i + k] * b[3 * k + j];
            c[3 * i + j] = acc;
        }
}

int fluxcal_params_to_affine(const fluxcal_params *params, fluxcal_affine *affine)
{
    static const double zero[3] = {0.0, 0.0, 0.0};
    fluxcal_affine out;
    double mtm[9], evec[9], eval[3], scratch[12], root[9], inverse_root[9];
    double axis_sq, cosine;
    int rc, i, j, k;
    if (params == NULL || affine == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (affine->version != FLUXCAL_AFFINE_VERSION)
        return FLUXCAL_ERR_VERSION;
    rc = fluxcal_params_check(params);
    if (rc != FLUXCAL_OK)
        return rc;
    out.version = FLUXCAL_AFFINE_VERSION;
    forward_one(params, zero, out.offset_nT);
    /* M = K^-1 A^-1, A^-1 = [[1, -alpha, alpha gamma - beta], [0, 1, -gamma], [0, 0, 1]] */
    {
        double alpha = params->nonorth_rad[0], beta = params->nonorth_rad[1];
        double gamma = params->nonorth_rad[2];
        double a_inv[9] = {1.0, -alpha, alpha * gamma - beta, 0.0, 1.0, -gamma, 0.0, 0.0, 1.0};
        for (i = 0; i < 3; i++)
            for (j = 0; j < 3; j++)
                out.matrix[3 * i + j] = a_inv[3 * i + j] / params->scale[i];
    }
    /* S = V diag(sqrt(l)) V^T from M^T M = V diag(l) V^T; R = M S^-1. The
     * scales are checked positive, so M is invertible and every l > 0. */
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            double acc = 0.0;
            for (k = 0; k < 3; k++)
                acc += out.matrix[3 * k + i] * out.matrix[3 * k + j];
            mtm[3 * i + j] = acc;
        }
    if (fluxcal_symmetric_eigen(3, mtm, eval, evec, scratch) != 0 || !(eval[2] > 0.0))
        return FLUXCAL_ERR_BAD_PARAMS;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            double s = 0.0, s_inv = 0.0;
            for (k = 0; k < 3; k++) {
                double vv = evec[3 * i + k] * evec[3 * j + k];
                s += vv * sqrt(eval[k]);
                s_inv += vv / sqrt(eval[k]);
            }
            root[3 * i + j] = s;
            inverse_root[3 * i + j] = s_inv;
        }
    /* exactly symmetric, whatever the rounding of the sums */
    for (i = 0; i < 3; i++)
        for (j = 0; j < i; j++)
            root[3 * i + j] = root[3 * j + i] = 0.5 * (root[3 * i + j] + root[3 * j + i]);
    memcpy(out.symmetric, root, sizeof root);
    product3(out.matrix, inverse_root, out.rotation);
    axis_sq = 0.0;
    for (i = 0; i < 3; i++) {
        int a = (i + 1) % 3, b = (i + 2) % 3;
        double d = out.rotation[3 * b + a] - out.rotation[3 * a + b];
        axis_sq += d * d;
    }
    cosine = 0.5 * (out.rotation[0] + out.rotation[4] + out.rotation[8] - 1.0);
    out.rotation_rad = atan2(0.5 * sqrt(axis_sq), cosine);
    *affine = out;
    return FLUXCAL_OK;
}

int fluxcal_quaternion_from_euler(double roll_rad, double pitch_rad, double yaw_rad, double q[4])
{
    double cr, sr, cp, sp, cy, sy;
    if (q == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (!isfinite(roll_rad) || !isfinite(pitch_rad) || !isfinite(yaw_rad))
        return FLUXCAL_ERR_NONFINITE;
    cr = cos(0.5 * roll_rad);
    sr = sin(0.5 * roll_rad);
    cp = cos(0.5 * pitch_rad);
    sp = sin(0.5 * pitch_rad);
    cy = cos(0.5 * yaw_rad);
    sy = sin(0.5 * yaw_rad);
    q[0] = cr * cp * cy + sr * sp * sy;
    q[1] = sr * cp * cy - cr * sp * sy;
    q[2] = cr * sp * cy + sr * cp * sy;
    q[3] = cr * cp * sy - sr * sp * cy;
    return FLUXCAL_OK;
}

/* the same pi as common/angles.h: degrees become the radians the CLI and
 * Python would make of them */
#define PI_FOR_ANGLES 3.14159265358979323846

int fluxcal_quaternions_from_euler_deg(size_t n, const double *roll_pitch_yaw_deg, double *q)
{
    size_t k;
    if (n > 0 && (roll_pitch_yaw_deg == NULL || q == NULL))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    for (k = 0; k < n; k++) {
        const double *a = roll_pitch_yaw_deg + 3 * k;
        int rc;
        if (!(isfinite(a[0]) && isfinite(a[1]) && isfinite(a[2])))
            return FLUXCAL_ERR_NONFINITE;
        if (fabs(a[0]) > 180.0 || fabs(a[1]) > 90.0 || fabs(a[2]) > 360.0)
            return FLUXCAL_ERR_INVALID_ARGUMENT;
        rc = fluxcal_quaternion_from_euler(a[0] * (PI_FOR_ANGLES / 180.0),
                                           a[1] * (PI_FOR_ANGLES / 180.0),
                                           a[2] * (PI_FOR_ANGLES / 180.0), q + 4 * k);
        if (rc != FLUXCAL_OK)
            return rc;
    }
    return FLUXCAL_OK;
}

int fluxcal_quaternion_from_rotation(const double r[9], double q[4])
{
    double trace, s;
    int i;
    if (r == NULL || q == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    for (i = 0; i < 9; i++)
        if (!isfinite(r[i]))
            return FLUXCAL_ERR_NONFINITE;
    /* Shepperd's choice of the largest of the four, for accuracy */
    trace = r[0] + r[4] + r[8];
    if (trace > r[0] && trace > r[4] && trace > r[8]) {
        s = 2.0 * sqrt(1.0 + trace);
        q[0] = 0.25 * s;
        q[1] = (r[7] - r[5]) / s;
        q[2] = (r[2] - r[6]) / s;
        q[3] = (r[3] - r[1]) / s;
    } else if (r[0] > r[4] && r[0] > r[8]) {
        s = 2.0 * sqrt(1.0 + r[0] - r[4] - r[8]);
        q[0] = (r[7] - r[5]) / s;
        q[1] = 0.25 * s;
        q[2] = (r[1] + r[3]) / s;
        q[3] = (r[2] + r[6]) / s;
    } else if (r[4] > r[8]) {
        s = 2.0 * sqrt(1.0 + r[4] - r[0] - r[8]);
        q[0] = (r[2] - r[6]) / s;
        q[1] = (r[1] + r[3]) / s;
        q[2] = 0.25 * s;
        q[3] = (r[5] + r[7]) / s;
    } else {
        s = 2.0 * sqrt(1.0 + r[8] - r[0] - r[4]);
        q[0] = (r[3] - r[1]) / s;
        q[1] = (r[2] + r[6]) / s;
        q[2] = (r[5] + r[7]) / s;
        q[3] = 0.25 * s;
    }
    if (q[0] < 0.0)
        for (i = 0; i < 4; i++)
            q[i] = -q[i];
    return FLUXCAL_OK;
}

int fluxcal_quaternion_check(const double q[4])
{
    double norm = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    if (!isfinite(norm))
        return FLUXCAL_ERR_NONFINITE;
    return fabs(sqrt(norm) - 1.0) <= 1e-6 ? FLUXCAL_OK : FLUXCAL_ERR_INVALID_ARGUMENT;
}

void fluxcal_quaternion_matrix(const double q[4], double c[9])
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    c[0] = 1.0 - 2.0 * (y * y + z * z);
    c[1] = 2.0 * (x * y - w * z);
    c[2] = 2.0 * (x * z + w * y);
    c[3] = 2.0 * (x * y + w * z);
    c[4] = 1.0 - 2.0 * (x * x + z * z);
    c[5] = 2.0 * (y * z - w * x);
    c[6] = 2.0 * (x * z - w * y);
    c[7] = 2.0 * (y * z + w * x);
    c[8] = 1.0 - 2.0 * (x * x + y * y);
}

int fluxcal_rotate_by_quaternions(size_t n, const double *q, const double *v, double *out)
{
    size_t k;
    if (n > 0 && (q == NULL || v == NULL || out == NULL))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    for (k = 0; k < n; k++) {
        const double *x = v + 3 * k;
        double c[9], y[3];
        int i, rc = fluxcal_quaternion_check(q + 4 * k);
        if (rc != FLUXCAL_OK)
            return rc;
        fluxcal_quaternion_matrix(q + 4 * k, c);
        for (i = 0; i < 3; i++)
            y[i] = c[3 * i] * x[0] + c[3 * i + 1] * x[1] + c[3 * i + 2] * x[2];
        memcpy(out + 3 * k, y, sizeof y);
    }
    return FLUXCAL_OK;
}

/* b taken on a's side of the sphere (q and -q are one attitude). */
static void near_side(const double a[4], const double b[4], double out[4])
{
    double dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
    int i;
    for (i = 0; i < 4; i++)
        out[i] = dot < 0.0 ? -b[i] : b[i];
}

int fluxcal_attitudes_at(size_t n, const double *times_s, const double *q, size_t m,
                         const double *at_s, double *out_q)
{
    size_t k, j, i = 0;
    if (m > 0 && (n < 2 || times_s == NULL || q == NULL || at_s == NULL || out_q == NULL))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    for (j = 0; m > 0 && j < n; j++) {
        int rc = fluxcal_quaternion_check(q + 4 * j);
        if (!isfinite(times_s[j]))
            return FLUXCAL_ERR_NONFINITE;
        if (rc != FLUXCAL_OK)
            return rc;
        if (j > 0 && !(times_s[j] > times_s[j - 1]))
            return FLUXCAL_ERR_INVALID_ARGUMENT;
    }
    for (k = 0; k < m; k++) {
        double t = at_s[k], p[4][4], u, h, m1[4], m2[4], norm = 0.0, *out = out_q + 4 * k;
        double h00, h10, h01, h11;
        int c;
        if (!isfinite(t))
            return FLUXCAL_ERR_NONFINITE;
        if (t < times_s[0] || t > times_s[n - 1])
            return FLUXCAL_ERR_INVALID_ARGUMENT;
        /* the interval [t_i, t_i+1] holding t: searched from the last one,
         * as the times asked for mostly rise */
        if (t < times_s[i])
            i = 0;
        {
            size_t low = i, high = n - 1;
            while (high - low > 1) {
                size_t mid = low + (high - low) / 2;
                if (times_s[mid] <= t)
                    low = mid;
                else
                    high = mid;
            }
            i = low;
        }
        if (t == times_s[i] || t == times_s[i + 1]) { /* a sample's own, as it is */
            memcpy(out, q + 4 * (t == times_s[i] ? i : i + 1), 4 * sizeof *out);
            continue;
        }
        h = times_s[i + 1] - times_s[i];
        u = (t - times_s[i]) / h;
        memcpy(p[1], q + 4 * i, sizeof p[1]);
        near_side(p[1], q + 4 * (i + 1), p[2]);
        if (i > 0 && i + 2 < n) {
            near_side(p[1], q + 4 * (i - 1), p[0]);
            near_side(p[2], q + 4 * (i + 2), p[3]);
        }
        for (c = 0; c < 4; c++) {
            /* the tangents, per interval; linear where a neighbour is missing */
            double chord = p[2][c] - p[1][c];
            int inner = i > 0 && i + 2 < n;
            m1[c] = inner ? (p[2][c] - p[0][c]) * h / (times_s[i + 1] - times_s[i - 1]) : chord;
            m2[c] = inner ? (p[3][c] - p[1][c]) * h / (times_s[i + 2] - times_s[i]) : chord;
        }
        h00 = (2.0 * u - 3.0) * u * u + 1.0;
        h10 = ((u - 2.0) * u + 1.0) * u;
        h01 = (3.0 - 2.0 * u) * u * u;
        h11 = (u - 1.0) * u * u;
        for (c = 0; c < 4; c++) {
            out[c] = h00 * p[1][c] + h10 * m1[c] + h01 * p[2][c] + h11 * m2[c];
            norm += out[c] * out[c];
        }
        norm = sqrt(norm);
        for (c = 0; c < 4; c++)
            out[c] /= norm;
    }
    return FLUXCAL_OK;
}

void fluxcal_euler_of_rotation(const double r[9], double rpy[3])
{
    rpy[0] = atan2(r[7], r[8]);
    rpy[1] = -asin(fmax(-1.0, fmin(1.0, r[6])));
    rpy[2] = atan2(r[3], r[0]);
}

void fluxcal_rotation_exp(const double t[3], double out[9])
{
    double angle = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]), k[3] = {0.0, 0.0, 0.0};
    double s = sin(angle), c = 1.0 - cos(angle);
    int i;
    if (angle > 0.0)
        for (i = 0; i < 3; i++)
            k[i] = t[i] / angle;
    out[0] = 1.0 - c * (k[1] * k[1] + k[2] * k[2]);
    out[1] = -s * k[2] + c * k[0] * k[1];
    out[2] = s * k[1] + c * k[0] * k[2];
    out[3] = s * k[2] + c * k[0] * k[1];
    out[4] = 1.0 - c * (k[0] * k[0] + k[2] * k[2]);
    out[5] = -s * k[0] + c * k[1] * k[2];
    out[6] = -s * k[1] + c * k[0] * k[2];
    out[7] = s * k[0] + c * k[1] * k[2];
    out[8] = 1.0 - c * (k[0] * k[0] + k[1] * k[1]);
}

void fluxcal_params_from_upper(const double w[9], const double b[3], fluxcal_params *p)
{
    double u01, u02, u12, kx = 1.0 / w[0], ky = 1.0 / w[4], kz = 1.0 / w[8];
    u01 = -w[1] * kx * ky;
    u12 = -w[5] * ky * kz;
    u02 = -(w[1] * u12 + w[2] * kz) * kx;
    p->bias_nT[0] = b[0];
    p->bias_nT[1] = b[1];
    p->bias_nT[2] = b[2];
    p->scale[0] = kx;
    p->scale[1] = ky;
    p->scale[2] = kz;
    p->nonorth_rad[0] = u01 / ky;
    p->nonorth_rad[1] = u02 / kz;
    p->nonorth_rad[2] = u12 / kz;
}
