// SPDX-License-Identifier: GPL-3.0-or-later
// The C++ header (include/fluxcal/fluxcal.hpp): every call gives what the C
// call gives, bit for bit and word for word; failures come as exceptions
// with the C status and message; what it owns is released and copied whole.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

extern "C" {
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>

#include <cmocka.h>
}

#include <fluxcal/fluxcal.hpp>

#define DATA FLUXCAL_TEST_DATA_DIR "/calfiles/"

namespace
{

std::string slurp(const std::string &path)
{
    std::ifstream in(path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
}

// A simulated chamber run: readings and temperatures.
struct run {
    std::vector<double> raw, temperature;
};

run chamber(std::size_t count)
{
    fluxcal_sim_options options;
    fluxcal_sim_options_init(&options, FLUXCAL_SIM_OPTIONS_VERSION);
    options.seed = 8;
    options.count = count;
    options.temperature_low_C = 5.0;
    options.temperature_high_C = 45.0;
    options.bias_tempco_nT_per_K[0] = 1.2;
    options.scale_tempco_per_K[1] = -2e-5;
    fluxcal::sim sim(options);
    fluxcal::sim::block block;
    assert_int_equal(sim.read(count, block), count);
    return {block.raw_nT, block.temperature_C};
}

template <class Call> int status_of(Call &&call)
{
    try {
        call();
    } catch (const fluxcal::error &e) {
        return e.status();
    }
    return FLUXCAL_OK;
}

// The whole calibration in one call, the same as the C call made by hand.
void test_calibrate_is_the_c_call(void **)
{
    run r = chamber(1500);
    fluxcal::calibrate_options options;
    options.field_nT = 50000.0;
    options.temperature_C = r.temperature.data();
    fluxcal::calibrate_result made = fluxcal::calibrate_full(options, 1500, r.raw.data());
    const fluxcal::calibration &cal = made.calibration();
    assert_int_equal(cal->kind, FLUXCAL_KIND_THERMAL);
    assert_true(cal.needs_temperature());

    std::vector<unsigned char> space(fluxcal_calibrate_workspace_size());
    fluxcal_calibrate_result *c = new fluxcal_calibrate_result;
    fluxcal_calibrate_result_init(c, FLUXCAL_CALIBRATE_RESULT_VERSION);
    assert_int_equal(
        fluxcal_calibrate(&options, 1500, r.raw.data(), nullptr, space.data(), space.size(), c),
        FLUXCAL_OK);
    assert_memory_equal(&c->calibration.params, &cal->params, sizeof cal->params);
    assert_memory_equal(c->calibration.thermal_covariance, cal->thermal_covariance,
                        sizeof cal->thermal_covariance);

    std::vector<double> want(r.raw.size());
    assert_int_equal(fluxcal_calibration_correct_n(&c->calibration, 1500, r.raw.data(),
                                                   r.temperature.data(), want.data()),
                     FLUXCAL_OK);
    assert_true(cal.correct(r.raw, r.temperature) == want);
    delete c;

    // the text is the library's, and reads back as the same text
    std::string json = cal.json();
    char *text = nullptr;
    std::size_t needed = 0;
    fluxcal_calibration_write(&cal.record(), nullptr, 0, &needed);
    text = static_cast<char *>(std::malloc(needed));
    fluxcal_calibration_write(&cal.record(), text, needed, &needed);
    assert_string_equal(json.c_str(), text);
    std::free(text);
    assert_string_equal(fluxcal::calibration::read(json).json().c_str(), json.c_str());
}

// A thermal calibration without temperatures, a sensor one with them: the
// core's statuses, thrown.
void test_correct_refuses_as_the_core_does(void **)
{
    run r = chamber(600);
    fluxcal::calibrate_options options;
    options.field_nT = 50000.0;
    options.temperature_C = r.temperature.data();
    fluxcal::calibration thermal = fluxcal::calibrate(options, 600, r.raw.data());
    assert_int_equal(status_of([&] { thermal.correct(r.raw); }), FLUXCAL_ERR_MISSING_COLUMN);
    fluxcal::calibration sensor;
    assert_false(sensor.needs_temperature());
    assert_int_equal(status_of([&] { sensor.correct(r.raw, r.temperature); }),
                     FLUXCAL_ERR_INVALID_ARGUMENT);
    std::vector<double> ragged(4, 0.0);
    assert_int_equal(status_of([&] { sensor.correct(ragged); }), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_true(sensor.correct(std::vector<double>{1.0, 2.0, 3.0}) ==
                (std::vector<double>{1.0, 2.0, 3.0}));
}

// Every hostile file: the status and the message C gives, as what().
void test_hostile_files_throw_the_c_message(void **)
{
    std::ifstream list(DATA "hostile/messages.tsv");
    std::string line;
    std::size_t checked = 0;
    while (std::getline(list, line)) {
        if (line.empty() || line[0] == '#')
            continue;
        std::size_t tab = line.find('\t');
        std::string name = line.substr(0, tab), message = line.substr(tab + 1);
        std::string path = DATA "hostile/" + name;
        try {
            fluxcal::calibration::read(slurp(path));
            fail_msg("%s was read", name.c_str());
        } catch (const fluxcal::error &e) {
            assert_int_equal(e.status(), FLUXCAL_ERR_BAD_FILE);
            assert_string_equal(e.what(), message.c_str());
            assert_string_equal(e.name(), "FLUXCAL_ERR_BAD_FILE");
        }
        try {
            fluxcal::calibration::load(path);
            fail_msg("%s was loaded", name.c_str());
        } catch (const fluxcal::error &e) {
            assert_string_equal(e.what(), (path + ": " + message).c_str());
        }
        checked++;
    }
    assert_true(checked >= 25);
    assert_int_equal(status_of([] { fluxcal::calibration::load(DATA "no-such.json"); }),
                     FLUXCAL_ERR_IO);
}

// Files of every earlier fluxcal load, and list the readings they set aside.
void test_old_files_load(void **)
{
    fluxcal::calibration c = fluxcal::calibration::read(slurp(DATA "v1.4-outliers.json"));
    assert_true(c->outliers_count > 0);
    assert_int_equal(c.outliers().size(), c->outliers_count);
    assert_ptr_equal(c->outliers, c.outliers().data());
    // a copy owns its own list
    fluxcal::calibration copy = c;
    assert_ptr_equal(copy->outliers, copy.outliers().data());
    assert_ptr_not_equal(copy->outliers, c->outliers);
    fluxcal::calibration moved = std::move(copy);
    assert_ptr_equal(moved->outliers, moved.outliers().data());
    fluxcal::calibration thermal = fluxcal::calibration::load(DATA "v1.4-thermal.json");
    assert_true(thermal.needs_temperature());
    assert_int_equal(thermal.warnings().size(),
                     fluxcal_calibration_warning_count(&thermal.record()));
}

void test_exports_and_warnings_are_the_c_text(void **)
{
    fluxcal::calibration c = fluxcal::calibration::load(DATA "v1.4-diagonal.json");
    fluxcal::export_options px4("px4");
    px4.instance = 2;
    std::string text = c.export_as(px4);
    std::vector<char> want(text.size() + 1);
    std::size_t needed = 0;
    assert_int_equal(
        fluxcal_calibration_export(&c.record(), &px4, want.data(), want.size(), &needed),
        FLUXCAL_OK);
    assert_string_equal(text.c_str(), want.data());
    assert_false(c.export_warnings(px4).empty()); // a reduced model
    assert_int_equal(c.warnings().size(), fluxcal_calibration_warning_count(&c.record()));
    fluxcal::export_options bad("ardupilot");
    bad.instance = 0;
    try {
        c.export_as(bad);
        fail_msg("instance 0 was exported");
    } catch (const fluxcal::error &e) {
        assert_int_equal(e.status(), FLUXCAL_ERR_INVALID_ARGUMENT);
        assert_non_null(std::strstr(e.what(), "numbered from 1 to 3"));
    }
    assert_int_equal(status_of([&] { c.export_as("no-such-format"); }),
                     FLUXCAL_ERR_INVALID_ARGUMENT);
}

void test_save_never_replaces_by_accident(void **)
{
    char dir[] = "/tmp/fluxcal-cpp-XXXXXX";
    assert_non_null(mkdtemp(dir));
    std::string path = std::string(dir) + "/cal.json";
    fluxcal::calibration c = fluxcal::calibration::load(DATA "v1.4-batch.json");
    c.save(path);
    assert_string_equal(slurp(path).c_str(), c.json().c_str());
    try {
        c.save(path);
        fail_msg("an existing file was replaced");
    } catch (const fluxcal::error &e) {
        assert_int_equal(e.status(), FLUXCAL_ERR_EXISTS);
        assert_non_null(std::strstr(e.what(), "cal.json"));
    }
    c.save(path, true);
    unlink(path.c_str());
    rmdir(dir);
}

void test_refusal_carries_the_result_and_the_words(void **)
{
    std::vector<double> raw = chamber(5).raw;
    fluxcal::calibrate_options options;
    options.field_nT = 50000.0;
    try {
        fluxcal::calibrate(options, 5, raw.data());
        fail_msg("five readings calibrated");
    } catch (const fluxcal::calibration_refused &e) {
        std::vector<char> words(512);
        std::size_t needed = 0;
        assert_int_equal(e.status(), FLUXCAL_ERR_TOO_FEW_SAMPLES);
        fluxcal_calibrate_refusal(&e.result(), e.status(), words.data(), words.size(), &needed);
        assert_string_equal(e.what(), words.data());
        assert_int_equal(e.result().calibration.samples, 5);
    }
}

// The attitude-aided fit through the options struct, as a C++ caller sets
// it: the bias and the mounting come back, and options that do not go
// together are refused in the library's words.
void test_attitude_through_the_options(void **)
{
    const double ned[3] = {20000.0, 1000.0, 45000.0}, bias[3] = {30.0, -20.0, 10.0};
    const std::size_t n = 400;
    std::vector<double> q(4 * n), raw(3 * n);
    for (std::size_t k = 0; k < n; k++) {
        double a = static_cast<double>(k), inverse[4], field[3];
        fluxcal_quaternion_from_euler(std::fmod(a * 0.7, 6.0) - 3.0, std::fmod(a * 0.37, 3.0) - 1.5,
                                      a * 0.11, &q[4 * k]);
        inverse[0] = q[4 * k];
        for (int i = 1; i < 4; i++)
            inverse[i] = -q[4 * k + i];
        assert_int_equal(fluxcal_rotate_by_quaternions(1, inverse, ned, field), FLUXCAL_OK);
        for (int i = 0; i < 3; i++)
            raw[3 * k + i] = field[i] + bias[i] + 0.5 * std::sin(a * 12.9898 + 78.233 * i);
    }
    fluxcal::calibrate_options options;
    options.attitude_q = q.data();
    std::memcpy(options.field_ned_nT, ned, sizeof ned);
    fluxcal::calibration c = fluxcal::calibrate(options, n, raw.data());
    assert_int_equal(c.record().reference, FLUXCAL_REFERENCE_ATTITUDE);
    assert_int_equal(c.record().kind, FLUXCAL_KIND_VECTOR);
    for (int i = 0; i < 3; i++) {
        assert_true(std::fabs(c.record().params.bias_nT[i] - bias[i]) < 1.0);
        assert_true(std::fabs(c.record().rotation[4 * i] - 1.0) < 1e-4);
    }
    // into NED, as the C call gives it
    {
        std::vector<double> body = c.correct(raw), want(3 * n), times(n);
        assert_int_equal(fluxcal_calibration_to_ned(&c.record(), n, body.data(), nullptr, n,
                                                    nullptr, q.data(), HUGE_VAL, want.data()),
                         FLUXCAL_OK);
        assert_true(c.to_ned(body, q) == want);
        assert_true(std::fabs(want[2] - ned[2]) < 5.0);
        for (std::size_t k = 0; k < n; k++)
            times[k] = 0.1 * static_cast<double>(k);
        std::vector<double> tracked = c.to_ned(body, times, times, q, HUGE_VAL);
        assert_true(std::fabs(tracked[3] - want[3]) < 1e-9);
        assert_int_equal(status_of([&] { c.to_ned(body, std::vector<double>(3)); }),
                         FLUXCAL_ERR_INVALID_ARGUMENT);
    }
    options.attitude_q = nullptr;
    try {
        fluxcal::calibrate(options, n, raw.data());
        fail_msg("the field's vector taken without an attitude");
    } catch (const fluxcal::calibration_refused &e) {
        std::vector<char> words(512);
        std::size_t needed = 0;
        assert_int_equal(e.status(), FLUXCAL_ERR_INVALID_ARGUMENT);
        fluxcal_calibrate_options_words(&options, 0, words.data(), words.size(), &needed);
        assert_string_equal(e.what(), words.data());
        assert_non_null(std::strstr(e.what(), "give the attitude too"));
    }
}

void test_device_reads_columns(void **)
{
    fluxcal::device dev("sim:seed=3,count=30,temperature=10/40");
    fluxcal::device::block block;
    std::size_t total = 0;
    assert_true(dev.has_temperature());
    assert_false(dev.has_reference());
    while (dev.read(8, 100, block) == FLUXCAL_DEVICE_OK) {
        assert_true(block.size() > 0 && block.size() <= 8);
        assert_int_equal(block.b_nT.size(), 3 * block.size());
        assert_true(std::isnan(block.ref_nT[0]));
        assert_true(block.temperature_C[0] >= 10.0 && block.temperature_C[0] <= 40.0);
        total += block.size();
    }
    assert_int_equal(total, 30);
    assert_int_equal(dev.counter(FLUXCAL_DEVICE_READINGS), 30);
    bool seed_listed = false;
    for (const auto &item : dev.metadata())
        seed_listed = seed_listed || (item.first == "sim.seed" && item.second == "3");
    assert_true(seed_listed);
    try {
        fluxcal::device("sim:temperature=warm");
        fail_msg("a bad URI opened");
    } catch (const fluxcal::device_error &e) {
        assert_int_equal(e.status(), FLUXCAL_DEVICE_ERR_USAGE);
        assert_non_null(std::strstr(e.what(), "temperature=warm"));
    }
}

void test_ekf_is_the_c_filter(void **)
{
    run r = chamber(400);
    fluxcal_ekf_options options;
    fluxcal_ekf_options_init(&options, FLUXCAL_EKF_OPTIONS_VERSION);
    options.field_nT = 50000.0;
    fluxcal::ekf filter(options);
    assert_int_equal(filter.update(400, r.raw.data()), 400);
    std::vector<double> space(fluxcal_ekf_workspace_size() / sizeof(double) + 1);
    fluxcal_ekf *c;
    fluxcal_params want, got = filter.estimate();
    assert_int_equal(fluxcal_ekf_init(space.data(), space.size() * sizeof(double), &options, &c),
                     FLUXCAL_OK);
    fluxcal_ekf_update_n(c, 400, r.raw.data(), nullptr, nullptr);
    fluxcal_ekf_estimate(c, &want);
    assert_memory_equal(&got, &want, sizeof got);
    assert_int_equal(filter.count(), fluxcal_ekf_count(c));
    assert_int_equal(filter.stats().accepted, filter.count());
    assert_int_equal(filter.covariance().size(), 81);
    fluxcal::calibration estimate = filter.calibration();
    assert_memory_equal(&estimate->params, &want, sizeof want);
    assert_int_equal(estimate->method, FLUXCAL_METHOD_EKF);
    // evaluated on what it took in, it is a file's calibration
    fluxcal::calibration evaluated = estimate.evaluated(r.raw, 50000.0);
    assert_true(evaluated->residual_rms_nT > 0.0 && evaluated->samples == 400);
    assert_true(estimate->residual_rms_nT == 0.0); // the original is untouched
    assert_false(evaluated.json().empty());
    assert_int_equal(status_of([&] { estimate.evaluated(r.raw, std::vector<double>(3)); }),
                     FLUXCAL_ERR_INVALID_ARGUMENT);
    double bad[3] = {NAN, 0.0, 0.0};
    assert_int_equal(filter.update(bad), FLUXCAL_ERR_NONFINITE);
}

} // namespace

int main()
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_calibrate_is_the_c_call),
        cmocka_unit_test(test_correct_refuses_as_the_core_does),
        cmocka_unit_test(test_hostile_files_throw_the_c_message),
        cmocka_unit_test(test_old_files_load),
        cmocka_unit_test(test_exports_and_warnings_are_the_c_text),
        cmocka_unit_test(test_save_never_replaces_by_accident),
        cmocka_unit_test(test_refusal_carries_the_result_and_the_words),
        cmocka_unit_test(test_attitude_through_the_options),
        cmocka_unit_test(test_device_reads_columns),
        cmocka_unit_test(test_ekf_is_the_c_filter),
    };
    return cmocka_run_group_tests(tests, nullptr, nullptr);
}
