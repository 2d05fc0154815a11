/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "internal.h"

double fluxcal_field_error(int i, double sd, const double x[9], double field)
{
    double offset = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    return i < 3 ? sd * field / fmax(field, offset) : sd * field;
}

unsigned int fluxcal_unobservable_mask(const double stddev[9], const double x[9], double field,
                                       double limit)
{
    unsigned int mask = 0;
    int i;
    for (i = 0; i < 9; i++)
        if (!(fluxcal_field_error(i, stddev[i], x, field) <= limit * field))
            mask |= FLUXCAL_PARAM_BIT(i);
    return mask;
}

/* t_nu(Phi(3)) / 3 for nu = 1 .. 100 (GSL's gsl_cdf_tdist_Pinv, computed
 * once: the core does not call GSL's iterative inverses, which may reach
 * its aborting error handler). */
static const double t_widening[100] = {
    78.600499, 6.402248, 3.072980, 2.206735, 1.835693, 1.634688, 1.509991, 1.425544, 1.364752,
    1.318979,  1.283312, 1.254759, 1.231396, 1.211934, 1.195474, 1.181376, 1.169166, 1.158490,
    1.149078,  1.140717, 1.133242, 1.126519, 1.120440, 1.114918, 1.109878, 1.105261, 1.101016,
    1.097100,  1.093475, 1.090111, 1.086981, 1.084060, 1.081329, 1.078769, 1.076366, 1.074105,
    1.071973,  1.069961, 1.068058, 1.066256, 1.064547, 1.062923, 1.061380, 1.059910, 1.058509,
    1.057172,  1.055894, 1.054672, 1.053503, 1.052383, 1.051308, 1.050277, 1.049286, 1.048334,
    1.047417,  1.046535, 1.045685, 1.044865, 1.044075, 1.043311, 1.042574, 1.041862, 1.041172,
    1.040505,  1.039860, 1.039234, 1.038628, 1.038041, 1.037471, 1.036918, 1.036381, 1.035859,
    1.035352,  1.034859, 1.034380, 1.033914, 1.033460, 1.033018, 1.032588, 1.032168, 1.031760,
    1.031361,  1.030973, 1.030594, 1.030224, 1.029863, 1.029511, 1.029167, 1.028830, 1.028502,
    1.028180,  1.027866, 1.027559, 1.027259, 1.026965, 1.026677, 1.026395, 1.026120, 1.025850,
    1.025585};

double fluxcal_student_quantile(double z, double nu)
{
    double z2 = z * z;
    double g1 = (z2 + 1.0) * z / 4.0;
    double g2 = ((5.0 * z2 + 16.0) * z2 + 3.0) * z / 96.0;
    double g3 = (((3.0 * z2 + 19.0) * z2 + 17.0) * z2 - 15.0) * z / 384.0;
    double g4 = ((((79.0 * z2 + 776.0) * z2 + 1482.0) * z2 - 1920.0) * z2 - 945.0) * z / 92160.0;
    return z + (g1 + (g2 + (g3 + g4 / nu) / nu) / nu) / nu;
}

double fluxcal_dof_widening(double dof)
{
    if (!(dof >= 1.0))
        return HUGE_VAL;
    if (dof <= 100.0)
        return t_widening[(int)dof - 1];
    return fluxcal_student_quantile(3.0, dof) / 3.0; /* to 2e-8 beyond 100 */
}

int fluxcal_too_many_outliers(size_t outliers, size_t n)
{
    return outliers > n / 4; /* 4 outliers > n, without the overflow */
}
