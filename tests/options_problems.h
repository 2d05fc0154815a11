/* SPDX-License-Identifier: GPL-3.0-or-later */
/* One options struct per problem fluxcal_calibrate_options_problem() finds,
 * for the core's test of the problems and the file library's of their
 * words. */
#ifndef FLUXCAL_TESTS_OPTIONS_PROBLEMS_H
#define FLUXCAL_TESTS_OPTIONS_PROBLEMS_H

#include <math.h>

#include <fluxcal/fluxcal.h>

static const int options_problem_expected[][2] = {
    {FLUXCAL_OPTIONS_NOT_FINITE, FLUXCAL_ERR_NONFINITE},
    {FLUXCAL_OPTIONS_NOT_FINITE, FLUXCAL_ERR_NONFINITE},
    {FLUXCAL_OPTIONS_NEGATIVE, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_METHOD, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_MODEL, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_EKF_MODEL, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_CONSISTENCY, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_OUTLIER_LIST, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_FIELD_MODEL, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_FIELD_TWICE, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_REFERENCE_TWICE, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_LOG_TIMES, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_TIMES_WITHOUT_LOG, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_VECTOR_TWICE, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_VECTOR_ALONE, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_ATTITUDE_ALONE, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_NED_WITHOUT_ATTITUDE, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_ATTITUDE_NO_FIELD, FLUXCAL_ERR_NO_FIELD},
    {FLUXCAL_OPTIONS_SIGMA_WITHOUT_FIELD, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_EKF_NO_FIELD, FLUXCAL_ERR_NO_FIELD},
    {FLUXCAL_OPTIONS_FIELD_TWICE, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_LAG_WITHOUT_ATTITUDE, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_LAG_WITHOUT_TIMES, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_NEGATIVE, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_AGAINST_INCOMPLETE, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_AGAINST_ALONE, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_GYRO_WITHOUT_TIMES, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_GYRO_ALONE, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_ATTITUDE_TWICE, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_ATTITUDE_LOG_TIMES, FLUXCAL_ERR_INVALID_ARGUMENT},
    {FLUXCAL_OPTIONS_AGAINST_LOG, FLUXCAL_ERR_INVALID_ARGUMENT}};

#define OPTIONS_PROBLEM_CASES (sizeof options_problem_expected / sizeof options_problem_expected[0])

/* Options set up for one problem each: case k makes problem options_problem_expected[k][0], refused
 * with status [k][1]. */
static inline void set_options_problem(int k, fluxcal_calibrate_options *o, double *arrays)
{
    switch (k) {
    case 0:
        o->noise_nT = NAN;
        break;
    case 1:
        o->field_ned_nT[2] = INFINITY;
        break;
    case 2:
        o->reference_noise_nT = -1.0;
        break;
    case 3:
        o->method = 7;
        break;
    case 4:
        o->model = 99;
        break;
    case 5:
        o->method = FLUXCAL_METHOD_EKF, o->field_nT = 5e4, o->model = FLUXCAL_MODEL_DIAGONAL;
        break;
    case 6:
        o->consistency_limit = 1.0;
        break;
    case 7:
        o->outlier_capacity = 4;
        break;
    case 8:
        o->field_model.source = 9;
        break;
    case 9:
        o->field_model.source = FLUXCAL_FIELD_IGRF, o->field_nT = 5e4;
        break;
    case 10:
        o->log_count = 2, o->log_t_s = o->log_nT = o->times_s = arrays;
        break;
    case 11:
        o->log_count = 2, o->log_t_s = o->log_nT = arrays;
        break;
    case 12:
        o->times_s = arrays;
        break;
    case 13:
        o->reference_vectors_nT = o->attitude_q = arrays;
        break;
    case 14:
        o->reference_vectors_nT = arrays, o->field_nT = 5e4;
        break;
    case 15:
        o->attitude_q = arrays, o->field_ned_nT[0] = 2e4, o->model = FLUXCAL_MODEL_AUTO;
        break;
    case 16:
        o->field_ned_nT[0] = 2e4;
        break;
    case 17:
        o->attitude_q = arrays;
        break;
    case 18:
        o->field_sigma_nT = 10.0;
        break;
    case 19:
        o->method = FLUXCAL_METHOD_EKF;
        break;
    case 20:
        o->attitude_q = arrays, o->field_ned_nT[0] = 2e4, o->field_nT = 5e4;
        break;
    case 21:
        o->estimate_lag = 1, o->times_s = arrays, o->field_nT = 5e4;
        break;
    case 22:
        o->attitude_q = arrays, o->field_ned_nT[0] = 2e4, o->lag_s = 0.1;
        break;
    case 23:
        o->max_lag_s = -1.0;
        break;
    case 24:
        o->against_raw_nT = arrays;
        break;
    case 25: /* (a record's address stands for one: the check looks at no byte of it) */
        o->against = (const fluxcal_calibration *)(const void *)arrays, o->against_raw_nT = arrays;
        o->field_nT = 5e4;
        break;
    case 26:
        o->gyro_rad_s = arrays;
        break;
    case 27:
        o->gyro_rad_s = o->times_s = arrays, o->method = FLUXCAL_METHOD_EKF, o->field_nT = 5e4;
        break;
    case 28:
        o->attitude_q = o->attitude_log_t_s = o->attitude_log_q = arrays;
        o->attitude_log_count = 2;
        break;
    case 29:
        o->attitude_log_t_s = o->attitude_log_q = arrays, o->attitude_log_count = 2;
        break;
    case 30:
        o->against_log_t_s = o->against_log_raw_nT = arrays, o->against_log_count = 2;
        break;
    default:
        break;
    }
}

#endif
