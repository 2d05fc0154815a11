/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "sensor_map.h"

struct fluxcal_ekf {
    uint32_t tag;
    double x[FLUXCAL_NPARAMS];
    /* P = S S^T, row-major. Potter's square-root form keeps P symmetric and
     * positive semi-definite by construction. */
    double sqrt_cov[FLUXCAL_NPARAMS * FLUXCAL_NPARAMS];
    double noise_var[3];
    double noise_trace;    /* tr(Sigma) */
    double noise_trace_sq; /* tr(Sigma^2) */
    double field_nT;
    double reference_var;
    double forgetting_gain; /* 1/sqrt(forgetting), applied to S */
    size_t count;
};

int fluxcal_ekf_options_init(fluxcal_ekf_options *options, unsigned int version)
{
    int i;
    if (options == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version != FLUXCAL_EKF_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(options, 0, sizeof *options);
    options->version = version;
    fluxcal_params_identity(&options->initial);
    for (i = 0; i < 3; i++) {
        options->initial_stddev[i] = 1000.0;
        options->initial_stddev[3 + i] = 0.05;
        options->initial_stddev[6 + i] = 0.05;
        options->noise_nT[i] = 1.0;
    }
    options->initial_covariance = NULL;
    options->field_nT = 0.0;
    options->reference_noise_nT = 0.0;
    options->forgetting = 1.0;
    return FLUXCAL_OK;
}

size_t fluxcal_ekf_workspace_size(void)
{
    return FLUXCAL_ALIGN_UP(sizeof(struct fluxcal_ekf));
}

static int check_options(const fluxcal_ekf_options *o)
{
    int i;
    if (o->version != FLUXCAL_EKF_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    if (!fluxcal_all_finite(o->initial_stddev, 9) || !fluxcal_all_finite(o->noise_nT, 3) ||
        !isfinite(o->field_nT) || !isfinite(o->reference_noise_nT) || !isfinite(o->forgetting))
        return FLUXCAL_ERR_NONFINITE;
    for (i = 0; i < 3; i++)
        if (o->noise_nT[i] < 0.0)
            return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (o->field_nT < 0.0 || o->reference_noise_nT < 0.0)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (!(o->forgetting > 0.0 && o->forgetting <= 1.0))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (o->initial_covariance == NULL) {
        for (i = 0; i < 9; i++)
            if (!(o->initial_stddev[i] > 0.0))
                return FLUXCAL_ERR_NOT_POSITIVE_DEFINITE;
    }
    return fluxcal_params_check(&o->initial);
}

static int initial_sqrt_cov(const fluxcal_ekf_options *o, double *s)
{
    const size_t n = FLUXCAL_NPARAMS;
    size_t i, j;
    if (o->initial_covariance == NULL) {
        memset(s, 0, n * n * sizeof *s);
        for (i = 0; i < n; i++)
            s[i * n + i] = o->initial_stddev[i];
        return FLUXCAL_OK;
    }
    if (!fluxcal_all_finite(o->initial_covariance, n * n))
        return FLUXCAL_ERR_NONFINITE;
    for (i = 0; i < n; i++)
        for (j = 0; j < i; j++) {
            double a = o->initial_covariance[i * n + j], b = o->initial_covariance[j * n + i];
            if (fabs(a - b) > 1e-12 * (fabs(a) + fabs(b)))
                return FLUXCAL_ERR_NOT_POSITIVE_DEFINITE;
        }
    if (fluxcal_cholesky_lower(n, o->initial_covariance, s) != 0)
        return FLUXCAL_ERR_NOT_POSITIVE_DEFINITE;
    return FLUXCAL_OK;
}

int fluxcal_ekf_init(void *workspace, size_t workspace_size, const fluxcal_ekf_options *options,
                     fluxcal_ekf **ekf)
{
    double s[FLUXCAL_NPARAMS * FLUXCAL_NPARAMS];
    struct fluxcal_ekf *f;
    int i, rc;
    if (ekf == NULL || options == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    *ekf = NULL;
    rc = check_options(options);
    if (rc != FLUXCAL_OK)
        return rc;
    rc = initial_sqrt_cov(options, s);
    if (rc != FLUXCAL_OK)
        return rc;
    rc = fluxcal_workspace_claim(workspace, workspace_size, fluxcal_ekf_workspace_size());
    if (rc != FLUXCAL_OK)
        return rc;
    f = (struct fluxcal_ekf *)workspace;
    fluxcal_params_to_vector(&options->initial, f->x);
    memcpy(f->sqrt_cov, s, sizeof s);
    f->noise_trace = 0.0;
    f->noise_trace_sq = 0.0;
    for (i = 0; i < 3; i++) {
        f->noise_var[i] = options->noise_nT[i] * options->noise_nT[i];
        f->noise_trace += f->noise_var[i];
        f->noise_trace_sq += f->noise_var[i] * f->noise_var[i];
    }
    f->field_nT = options->field_nT;
    f->reference_var = options->reference_noise_nT * options->reference_noise_nT;
    f->forgetting_gain = 1.0 / sqrt(options->forgetting);
    f->count = 0;
    f->tag = FLUXCAL_TAG_EKF;
    *ekf = f;
    return FLUXCAL_OK;
}

static int valid_handle(const fluxcal_ekf *ekf)
{
    return ekf != NULL && ekf->tag == FLUXCAL_TAG_EKF;
}

int fluxcal_ekf_update(fluxcal_ekf *ekf, const double raw_nT[3], const double *reference_nT)
{
    enum { N = FLUXCAL_NPARAMS };
    fluxcal_params current, next;
    sensor_map m;
    double u[3], g[N], phi[N], gain[N], x_new[N], s_new[N * N];
    double field, field_sq, u_sq, innovation, meas_var, innov_var, gamma;
    size_t i, j;

    if (!valid_handle(ekf) || raw_nT == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (!fluxcal_all_finite(raw_nT, 3))
        return FLUXCAL_ERR_NONFINITE;
    if (reference_nT != NULL) {
        if (!isfinite(*reference_nT))
            return FLUXCAL_ERR_NONFINITE;
        if (!(*reference_nT > 0.0))
            return FLUXCAL_ERR_BAD_REFERENCE;
        field = *reference_nT;
    } else {
        if (!(ekf->field_nT > 0.0))
            return FLUXCAL_ERR_INVALID_ARGUMENT;
        field = ekf->field_nT;
    }
    field_sq = field * field;

    fluxcal_params_from_vector(&current, ekf->x);
    sensor_map_from_params(&m, &current);
    sensor_map_gradient(&m, raw_nT, u, g);
    u_sq = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];

    /* z - h(x) = |u|^2 - |B|^2 = 2 B.eps + |eps|^2, whose mean given the
     * true field is +tr(Sigma). (The paper's -tr(Sigma) treats u as if it
     * did not contain eps; the difference is 2 tr(Sigma) nT^2, ~1e-4 nT of
     * field at sigma 1 nT.) The variance is the paper's with the estimate
     * standing in for the true field. */
    innovation = u_sq - field_sq - ekf->noise_trace;
    meas_var = 4.0 * (ekf->noise_var[0] * u[0] * u[0] + ekf->noise_var[1] * u[1] * u[1] +
                      ekf->noise_var[2] * u[2] * u[2]) +
               2.0 * ekf->noise_trace_sq + 4.0 * field_sq * ekf->reference_var;

    /* H = dh/dx = -2 g. Potter: phi = S^T H^T, a = phi.phi + R,
     * K = S phi / a, S' = S - gamma K phi^T, gamma = 1 / (1 + sqrt(R / a)). */
    for (j = 0; j < N; j++) {
        double acc = 0.0;
        for (i = 0; i < N; i++)
            acc += ekf->sqrt_cov[i * N + j] * g[i];
        phi[j] = -2.0 * ekf->forgetting_gain * acc;
    }
    innov_var = meas_var;
    for (j = 0; j < N; j++)
        innov_var += phi[j] * phi[j];
    if (!(innov_var > 0.0) || !isfinite(innov_var))
        return FLUXCAL_ERR_NUMERICAL;
    gamma = 1.0 / (1.0 + sqrt(meas_var / innov_var));
    for (i = 0; i < N; i++) {
        double acc = 0.0;
        for (j = 0; j < N; j++)
            acc += ekf->sqrt_cov[i * N + j] * phi[j];
        gain[i] = ekf->forgetting_gain * acc / innov_var;
        x_new[i] = ekf->x[i] + gain[i] * innovation;
    }
    for (i = 0; i < N; i++)
        for (j = 0; j < N; j++)
            s_new[i * N + j] =
                ekf->forgetting_gain * ekf->sqrt_cov[i * N + j] - gamma * gain[i] * phi[j];

    fluxcal_params_from_vector(&next, x_new);
    if (fluxcal_params_check(&next) != FLUXCAL_OK || !fluxcal_all_finite(s_new, N * N))
        return FLUXCAL_ERR_NUMERICAL;
    memcpy(ekf->x, x_new, sizeof x_new);
    memcpy(ekf->sqrt_cov, s_new, sizeof s_new);
    ekf->count++;
    return FLUXCAL_OK;
}

int fluxcal_ekf_update_n(fluxcal_ekf *ekf, size_t n, const double *raw_nT,
                         const double *reference_nT, size_t *processed)
{
    size_t k;
    int rc = FLUXCAL_OK;
    if (processed != NULL)
        *processed = 0;
    if (!valid_handle(ekf) || (n > 0 && raw_nT == NULL))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    for (k = 0; k < n; k++) {
        rc = fluxcal_ekf_update(ekf, raw_nT + 3 * k, reference_nT ? reference_nT + k : NULL);
        if (rc != FLUXCAL_OK)
            break;
    }
    if (processed != NULL)
        *processed = k;
    return rc;
}

int fluxcal_ekf_estimate(const fluxcal_ekf *ekf, fluxcal_params *params)
{
    if (!valid_handle(ekf) || params == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    fluxcal_params_from_vector(params, ekf->x);
    return FLUXCAL_OK;
}

int fluxcal_ekf_covariance(const fluxcal_ekf *ekf, double covariance[81])
{
    enum { N = FLUXCAL_NPARAMS };
    size_t i, j, k;
    if (!valid_handle(ekf) || covariance == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    for (i = 0; i < N; i++)
        for (j = 0; j <= i; j++) {
            double acc = 0.0;
            for (k = 0; k < N; k++)
                acc += ekf->sqrt_cov[i * N + k] * ekf->sqrt_cov[j * N + k];
            covariance[i * N + j] = acc;
            covariance[j * N + i] = acc;
        }
    return FLUXCAL_OK;
}

size_t fluxcal_ekf_count(const fluxcal_ekf *ekf)
{
    return valid_handle(ekf) ? ekf->count : 0;
}
