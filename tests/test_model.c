/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The error model: forward model, correction, validation, the affine form. */
#include "support.h"

static fluxcal_params example_params(void)
{
    fluxcal_params p;
    p.bias_nT[0] = 53.0;
    p.bias_nT[1] = -260.0;
    p.bias_nT[2] = 4100.0;
    p.scale[0] = 1.08;
    p.scale[1] = 0.93;
    p.scale[2] = 1.002;
    p.nonorth_rad[0] = 4.0 * DEG;
    p.nonorth_rad[1] = -3.0 * DEG;
    p.nonorth_rad[2] = 2.5 * DEG;
    return p;
}

/* B2 = A K (B + b) written out as the matrix product, independently of the
 * library's arrangement. */
static void explicit_forward(const fluxcal_params *p, const double b[3], double out[3])
{
    double a[3][3] = {{1.0, p->nonorth_rad[0], p->nonorth_rad[1]},
                      {0.0, 1.0, p->nonorth_rad[2]},
                      {0.0, 0.0, 1.0}};
    double v[3];
    int i, j;
    for (i = 0; i < 3; i++)
        v[i] = p->scale[i] * (b[i] + p->bias_nT[i]);
    for (i = 0; i < 3; i++) {
        out[i] = 0.0;
        for (j = 0; j < 3; j++)
            out[i] += a[i][j] * v[j];
    }
}

static void test_identity_is_a_no_op(void **state)
{
    fluxcal_params p;
    double in[3] = {12345.5, -678.25, 49999.0}, out[3];
    (void)state;
    fluxcal_params_identity(&p);
    assert_status(fluxcal_params_check(&p), FLUXCAL_OK);
    assert_status(fluxcal_correct(&p, in, out), FLUXCAL_OK);
    assert_memory_equal(in, out, sizeof in);
    assert_status(fluxcal_forward(&p, in, out), FLUXCAL_OK);
    assert_memory_equal(in, out, sizeof in);
}

static void test_forward_matches_matrix_product(void **state)
{
    fluxcal_params p = example_params();
    double b[3] = {31000.0, -22000.0, 30500.0}, expected[3], got[3];
    (void)state;
    explicit_forward(&p, b, expected);
    assert_status(fluxcal_forward(&p, b, got), FLUXCAL_OK);
    assert_near(got[0], expected[0], 1e-9);
    assert_near(got[1], expected[1], 1e-9);
    assert_near(got[2], expected[2], 1e-9);
}

static void test_correct_inverts_forward(void **state)
{
    enum { N = 1000 };
    fluxcal_params p = example_params();
    static double truth[3 * N], raw[3 * N], back[3 * N];
    size_t k;
    (void)state;
    for (k = 0; k < 3 * N; k++)
        truth[k] = 60000.0 * sin(0.7 * (double)k + 0.3) + 1000.0 * cos(3.1 * (double)k);
    assert_status(fluxcal_forward_n(&p, N, truth, raw), FLUXCAL_OK);
    assert_status(fluxcal_correct_n(&p, N, raw, back), FLUXCAL_OK);
    for (k = 0; k < 3 * N; k++)
        assert_near(back[k], truth[k], 1e-9 * 70000.0);
    /* single-sample calls agree with the array calls to the bit */
    for (k = 0; k < N; k += 97) {
        double one[3];
        assert_status(fluxcal_correct(&p, raw + 3 * k, one), FLUXCAL_OK);
        assert_memory_equal(one, back + 3 * k, sizeof one);
    }
}

static void test_in_place(void **state)
{
    fluxcal_params p = example_params();
    double data[6] = {1000.0, 2000.0, 3000.0, -4000.0, 5000.0, -6000.0}, copy[6], sep[6];
    (void)state;
    memcpy(copy, data, sizeof data);
    assert_status(fluxcal_correct_n(&p, 2, copy, sep), FLUXCAL_OK);
    assert_status(fluxcal_correct_n(&p, 2, data, data), FLUXCAL_OK);
    assert_memory_equal(data, sep, sizeof data);
    assert_status(fluxcal_forward_n(&p, 2, data, data), FLUXCAL_OK);
    assert_near(data[0], copy[0], 1e-9);
    assert_near(data[5], copy[5], 1e-9);
}

static void test_vector_order_is_the_papers(void **state)
{
    fluxcal_params p = example_params(), q;
    double x[9];
    (void)state;
    fluxcal_params_to_vector(&p, x);
    assert_true(x[FLUXCAL_P_BX] == p.bias_nT[0] && x[FLUXCAL_P_BZ] == p.bias_nT[2]);
    assert_true(x[FLUXCAL_P_KY] == p.scale[1]);
    assert_true(x[FLUXCAL_P_ALPHA] == p.nonorth_rad[0] && x[FLUXCAL_P_GAMMA] == p.nonorth_rad[2]);
    fluxcal_params_from_vector(&q, x);
    assert_memory_equal(&p, &q, sizeof p);
    assert_int_equal(sizeof(fluxcal_params), 9 * sizeof(double));
}

static void test_validation(void **state)
{
    fluxcal_params p;
    double in[3] = {1.0, 2.0, 3.0}, out[3] = {7.0, 7.0, 7.0};
    (void)state;
    assert_status(fluxcal_params_check(NULL), FLUXCAL_ERR_INVALID_ARGUMENT);

    p = example_params();
    p.scale[1] = 0.0;
    assert_status(fluxcal_params_check(&p), FLUXCAL_ERR_BAD_PARAMS);
    p.scale[1] = -1.0;
    assert_status(fluxcal_params_check(&p), FLUXCAL_ERR_BAD_PARAMS);
    p.scale[1] = 1e-320; /* its inverse overflows: not invertible in doubles */
    assert_status(fluxcal_params_check(&p), FLUXCAL_ERR_BAD_PARAMS);

    p = example_params();
    p.nonorth_rad[2] = 0.6;
    assert_status(fluxcal_params_check(&p), FLUXCAL_ERR_BAD_PARAMS);

    p = example_params();
    p.bias_nT[0] = NAN;
    assert_status(fluxcal_params_check(&p), FLUXCAL_ERR_NONFINITE);
    assert_status(fluxcal_correct(&p, in, out), FLUXCAL_ERR_NONFINITE);
    /* a refused call writes nothing */
    assert_true(out[0] == 7.0 && out[1] == 7.0 && out[2] == 7.0);
    p = example_params();
    p.scale[2] = INFINITY;
    assert_status(fluxcal_params_check(&p), FLUXCAL_ERR_NONFINITE);
    p = example_params();
    p.nonorth_rad[1] = -INFINITY;
    assert_status(fluxcal_forward_n(&p, 1, in, out), FLUXCAL_ERR_NONFINITE);
}

static void test_null_arguments(void **state)
{
    fluxcal_params p = example_params();
    double v[9] = {1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0};
    (void)state;
    assert_status(fluxcal_correct(NULL, v, v), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_correct(&p, NULL, v), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_correct(&p, v, NULL), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_forward(&p, NULL, v), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_correct_n(&p, 2, NULL, v), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_forward_n(&p, 2, v, NULL), FLUXCAL_ERR_INVALID_ARGUMENT);
    /* nothing to do is not an error, and touches nothing */
    assert_status(fluxcal_correct_n(&p, 0, NULL, NULL), FLUXCAL_OK);
    fluxcal_params_identity(NULL);
    fluxcal_params_to_vector(NULL, v);
    fluxcal_params_from_vector(NULL, v);
}

static void test_nonfinite_sample_stays_local(void **state)
{
    fluxcal_params p = example_params();
    double data[9] = {1000.0, 2000.0, 3000.0, NAN, 0.0, 0.0, 4000.0, 5000.0, 6000.0}, out[9];
    (void)state;
    assert_status(fluxcal_correct_n(&p, 3, data, out), FLUXCAL_OK);
    assert_true(isfinite(out[0]) && isfinite(out[1]) && isfinite(out[2]));
    assert_true(isnan(out[3]));
    assert_true(isfinite(out[6]) && isfinite(out[7]) && isfinite(out[8]));
}

static void matrix_product(const double *a, const double *b, double *c)
{
    int i, j, k;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            c[3 * i + j] = 0.0;
            for (k = 0; k < 3; k++)
                c[3 * i + j] += a[3 * i + k] * b[3 * k + j];
        }
}

/* The affine form is the correction (against fluxcal_correct on readings),
 * its factors are a rotation and a symmetric positive definite matrix, and
 * the rotation's angle is the one its matrix turns by. */
static void test_affine_form_is_the_correction(void **state)
{
    fluxcal_params p = example_params();
    fluxcal_affine f;
    double rs[9], rtr[9], rt[9], det, zero[3] = {0.0, 0.0, 0.0}, o[3];
    int i, j, k;
    (void)state;
    f.version = FLUXCAL_AFFINE_VERSION;
    assert_status(fluxcal_params_to_affine(&p, &f), FLUXCAL_OK);
    assert_status(fluxcal_forward(&p, zero, o), FLUXCAL_OK);
    for (i = 0; i < 3; i++)
        assert_near(f.offset_nT[i], o[i], 1e-12 * fabs(o[i]));
    for (k = 0; k < 20; k++) {
        double raw[3], want[3], got[3];
        for (i = 0; i < 3; i++)
            raw[i] = 40000.0 * sin(1.7 * k + 2.1 * i) + 300.0 * i;
        assert_status(fluxcal_correct(&p, raw, want), FLUXCAL_OK);
        for (i = 0; i < 3; i++) {
            got[i] = 0.0;
            for (j = 0; j < 3; j++)
                got[i] += f.matrix[3 * i + j] * (raw[j] - f.offset_nT[j]);
            assert_near(got[i], want[i], 1e-9);
        }
    }
    matrix_product(f.rotation, f.symmetric, rs);
    for (i = 0; i < 9; i++)
        assert_near(rs[i], f.matrix[i], 1e-14);
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            rt[3 * i + j] = f.rotation[3 * j + i];
            assert_true(f.symmetric[3 * i + j] == f.symmetric[3 * j + i]);
        }
    matrix_product(rt, f.rotation, rtr);
    for (i = 0; i < 9; i++)
        assert_near(rtr[i], i % 4 == 0 ? 1.0 : 0.0, 1e-14);
    det = f.rotation[0] * (f.rotation[4] * f.rotation[8] - f.rotation[5] * f.rotation[7]) -
          f.rotation[1] * (f.rotation[3] * f.rotation[8] - f.rotation[5] * f.rotation[6]) +
          f.rotation[2] * (f.rotation[3] * f.rotation[7] - f.rotation[4] * f.rotation[6]);
    assert_near(det, 1.0, 1e-14);
    /* positive definite: every leading minor positive */
    assert_true(f.symmetric[0] > 0.0);
    assert_true(f.symmetric[0] * f.symmetric[4] - f.symmetric[1] * f.symmetric[3] > 0.0);
    assert_near(cos(f.rotation_rad), 0.5 * (f.rotation[0] + f.rotation[4] + f.rotation[8] - 1.0),
                1e-14);
    /* a few degrees of non-orthogonality turn the frame by about as much */
    assert_true(f.rotation_rad > 0.5 * DEG && f.rotation_rad < 5.0 * DEG);
}

/* Orthogonal axes: nothing to turn, and the symmetric factor is K^-1. */
static void test_affine_form_of_orthogonal_axes(void **state)
{
    fluxcal_params p = example_params();
    fluxcal_affine f;
    int i;
    (void)state;
    for (i = 0; i < 3; i++)
        p.nonorth_rad[i] = 0.0;
    f.version = FLUXCAL_AFFINE_VERSION;
    assert_status(fluxcal_params_to_affine(&p, &f), FLUXCAL_OK);
    assert_near(f.rotation_rad, 0.0, 1e-15);
    for (i = 0; i < 9; i++) {
        double diagonal = i % 4 == 0 ? 1.0 / p.scale[i / 4] : 0.0;
        assert_near(f.symmetric[i], diagonal, 1e-15);
        assert_near(f.rotation[i], i % 4 == 0 ? 1.0 : 0.0, 1e-15);
    }
}

static void test_affine_form_refuses_bad_input(void **state)
{
    fluxcal_params p = example_params();
    fluxcal_affine f, before;
    (void)state;
    memset(&f, 0x5a, sizeof f);
    f.version = FLUXCAL_AFFINE_VERSION;
    before = f;
    assert_status(fluxcal_params_to_affine(NULL, &f), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_params_to_affine(&p, NULL), FLUXCAL_ERR_INVALID_ARGUMENT);
    f.version = 2;
    assert_status(fluxcal_params_to_affine(&p, &f), FLUXCAL_ERR_VERSION);
    f.version = FLUXCAL_AFFINE_VERSION;
    p.scale[1] = 0.0;
    assert_status(fluxcal_params_to_affine(&p, &f), FLUXCAL_ERR_BAD_PARAMS);
    p.scale[1] = NAN;
    assert_status(fluxcal_params_to_affine(&p, &f), FLUXCAL_ERR_NONFINITE);
    assert_memory_equal(&f, &before, sizeof f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_identity_is_a_no_op),
        cmocka_unit_test(test_forward_matches_matrix_product),
        cmocka_unit_test(test_correct_inverts_forward),
        cmocka_unit_test(test_in_place),
        cmocka_unit_test(test_vector_order_is_the_papers),
        cmocka_unit_test(test_validation),
        cmocka_unit_test(test_null_arguments),
        cmocka_unit_test(test_nonfinite_sample_stays_local),
        cmocka_unit_test(test_affine_form_is_the_correction),
        cmocka_unit_test(test_affine_form_of_orthogonal_axes),
        cmocka_unit_test(test_affine_form_refuses_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
