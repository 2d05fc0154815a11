/* SPDX-License-Identifier: GPL-3.0-or-later */
/* How well parameters describe readings: the modulus figures and the
 * coverage, for fluxcal_evaluate() and the pipeline's stages. */
#include "calibrate_stages.h"

#define FIGURES_V1_SIZE offsetof(fluxcal_figures, raw_radius_nT)

int fluxcal_figures_init(fluxcal_figures *figures, unsigned int version)
{
    if (figures == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version < 1 || version > FLUXCAL_FIGURES_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(figures, 0, version == 1 ? FIGURES_V1_SIZE : sizeof *figures);
    figures->version = version;
    return FLUXCAL_OK;
}

/* |v| without overflow or underflow on the way: the plain expression where
 * it is exact enough, scaled by the largest component outside that range.
 * HUGE_VAL when the modulus itself is beyond the doubles. */
double calibrate_modulus(const double v[3])
{
    double m = fmax(fabs(v[0]), fmax(fabs(v[1]), fabs(v[2]))), a, b, c;
    if (m > 1e-150 && m < 1e150)
        return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (m == 0.0)
        return 0.0;
    a = v[0] / m;
    b = v[1] / m;
    c = v[2] / m;
    return m * sqrt(a * a + b * b + c * c);
}

int calibrate_usable(const double *raw, const double *reference, size_t k)
{
    return fluxcal_all_finite(raw + 3 * k, 3) && isfinite(calibrate_modulus(raw + 3 * k)) &&
           (reference == NULL || (isfinite(reference[k]) && reference[k] > 0.0));
}

/* The figures over the usable samples (all of them, unless skip_unusable
 * lets the filter's refusals pass). The sums run in sample order; when one
 * overflows, a second pass sums the residuals scaled by the largest. */
int calibrate_figures(const fluxcal_params *params, size_t n, const double *raw,
                      const double *reference, double field, int skip_unusable,
                      fluxcal_figures *fig)
{
    fluxcal_params identity;
    sensor_map m;
    double largest_before = 0.0, largest_after = 0.0;
    size_t k, used = 0;
    int pass;
    sensor_map_from_params(&m, params);
    for (pass = 0; pass < 2; pass++) {
        double before = 0.0, after = 0.0, ref_sum = 0.0;
        double scale_b = pass && largest_before > 0.0 ? largest_before : 1.0;
        double scale_a = pass && largest_after > 0.0 ? largest_after : 1.0;
        used = 0;
        for (k = 0; k < n; k++) {
            const double *b = raw + 3 * k;
            double w[3], u[3], ref, eb, ea;
            if (!calibrate_usable(raw, reference, k)) {
                if (!skip_unusable)
                    return reference != NULL && isfinite(reference[k]) && fluxcal_all_finite(b, 3)
                               ? FLUXCAL_ERR_BAD_REFERENCE
                               : FLUXCAL_ERR_NONFINITE;
                continue;
            }
            ref = reference != NULL ? reference[k] : field;
            sensor_map_correct(&m, b, w, u);
            if (!isfinite(calibrate_modulus(u))) { /* the correction overflows */
                if (!skip_unusable)
                    return FLUXCAL_ERR_NONFINITE;
                continue;
            }
            eb = (calibrate_modulus(b) - ref) / scale_b;
            ea = (calibrate_modulus(u) - ref) / scale_a;
            before += eb * eb;
            after += ea * ea;
            largest_before = fmax(largest_before, fabs(eb));
            largest_after = fmax(largest_after, fabs(ea));
            ref_sum += pass ? ref / (double)n : ref;
            used++;
        }
        if (used == 0)
            return FLUXCAL_ERR_NONFINITE;
        fig->raw_rms_nT = scale_b * sqrt(before / (double)used);
        fig->residual_rms_nT = scale_a * sqrt(after / (double)used);
        fig->field_nT = reference == NULL ? field
                        : pass            ? ref_sum * ((double)n / (double)used)
                                          : ref_sum / (double)used;
        if (isfinite(fig->raw_rms_nT) && isfinite(fig->residual_rms_nT) && isfinite(fig->field_nT))
            break;
    }
    fluxcal_params_identity(&identity);
    fluxcal_coverage(&identity, n, raw, &fig->coverage_raw);
    fluxcal_coverage(params, n, raw, &fig->coverage);
    return FLUXCAL_OK;
}

double calibrate_raw_radius(size_t n, const double *raw)
{
    double sum = 0.0;
    size_t k, used = 0;
    for (k = 0; k < n; k++) {
        double m = calibrate_modulus(raw + 3 * k);
        if (isfinite(m)) {
            sum += m;
            used++;
        }
    }
    return used > 0 ? sum / (double)used : 0.0;
}

int fluxcal_evaluate(const fluxcal_params *params, size_t n, const double *raw_nT,
                     const double *reference_nT, double field_nT, fluxcal_figures *figures)
{
    fluxcal_figures all;
    unsigned int version;
    int rc;
    if (figures == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    version = figures->version;
    if (version < 1 || version > FLUXCAL_FIGURES_VERSION)
        return FLUXCAL_ERR_VERSION;
    rc = fluxcal_params_check(params);
    if (rc != FLUXCAL_OK)
        return rc;
    if (n == 0 || raw_nT == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (reference_nT == NULL) {
        if (!isfinite(field_nT))
            return FLUXCAL_ERR_NONFINITE;
        if (!(field_nT > 0.0))
            return FLUXCAL_ERR_INVALID_ARGUMENT;
    }
    fluxcal_figures_init(&all, FLUXCAL_FIGURES_VERSION);
    rc = calibrate_figures(params, n, raw_nT, reference_nT, field_nT, 0, &all);
    if (rc != FLUXCAL_OK)
        return rc;
    all.raw_radius_nT = calibrate_raw_radius(n, raw_nT);
    memcpy(figures, &all, version == 1 ? FIGURES_V1_SIZE : sizeof all);
    figures->version = version;
    return FLUXCAL_OK;
}

/* The readings' size over the field: their median modulus, and their
 * spread about their centroid, each over |B|. A hard-iron offset moves the
 * first, a narrow cap of attitudes shrinks the second; readings in another
 * unit than the field's move both by the same factor. The one nearer 1 is
 * the ratio. 0 when there is no field (relative) to compare with. */
double calibrate_radius_ratio(size_t n, const double *raw, double field)
{
    fluxcal_median moduli;
    double mean[3] = {0.0, 0.0, 0.0}, sum_sq = 0.0, spread, by_modulus, by_spread;
    size_t k, used = 0;
    int a;
    if (!(field > 0.0))
        return 0.0;
    fluxcal_median_reset(&moduli);
    for (k = 0; k < n; k++) {
        const double *r = raw + 3 * k;
        double m = calibrate_modulus(r);
        if (!isfinite(m))
            continue;
        fluxcal_median_add(&moduli, m);
        for (a = 0; a < 3; a++)
            mean[a] += r[a];
        sum_sq += m * m;
        used++;
    }
    if (used == 0)
        return 0.0;
    for (a = 0; a < 3; a++)
        mean[a] /= (double)used;
    spread = sqrt(fmax(
        sum_sq / (double)used - (mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2]), 0.0));
    by_modulus = fluxcal_median_value(&moduli) / field;
    by_spread = spread / field;
    return fabs(log(by_modulus)) < fabs(log(by_spread)) ? by_modulus : by_spread;
}

int fluxcal_calibration_evaluate(fluxcal_calibration *calibration, size_t n, const double *raw_nT,
                                 const double *reference_nT, double field_nT)
{
    fluxcal_figures figures;
    int rc = fluxcal_calibration_check(calibration);
    if (rc != FLUXCAL_OK)
        return rc;
    fluxcal_figures_init(&figures, FLUXCAL_FIGURES_VERSION);
    rc = fluxcal_evaluate(&calibration->params, n, raw_nT, reference_nT, field_nT, &figures);
    if (rc != FLUXCAL_OK)
        return rc;
    calibration->samples = n;
    calibration->raw_rms_nT = figures.raw_rms_nT;
    calibration->residual_rms_nT = figures.residual_rms_nT;
    calibration->coverage_raw = figures.coverage_raw;
    calibration->coverage = figures.coverage;
    calibration->raw_radius_nT = figures.raw_radius_nT;
    calibration->reference =
        reference_nT != NULL ? FLUXCAL_REFERENCE_PER_SAMPLE : FLUXCAL_REFERENCE_CONSTANT;
    calibration->field_nT = figures.field_nT;
    if (calibration->version >= 2)
        calibration->radius_ratio = calibrate_radius_ratio(n, raw_nT, figures.field_nT);
    return FLUXCAL_OK;
}
