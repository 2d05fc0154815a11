// SPDX-License-Identifier: GPL-3.0-or-later
// fluxcal for C++17: the C calls of libfluxcal, libfluxcal-file and
// libfluxcal-device with their buffers owned (RAII) and their failures
// thrown, carrying the status and the library's own message. It adds no
// behaviour: every number, every word and every file comes from the C
// libraries, so what a C++ program gets is what fluxcal-cli and Python get.
//
//     auto cal = fluxcal::calibration::load("calibration.json");
//     fluxcal::device dev("sim:count=600,temperature=10/40");
//     fluxcal::device::block readings;
//     while (dev.read(256, 1000, readings) != FLUXCAL_DEVICE_END) {
//         auto corrected = cal.needs_temperature()
//                              ? cal.correct(readings.b_nT, readings.temperature_C)
//                              : cal.correct(readings.b_nT);
//         ...
//     }
//
// (examples/instrument.cpp is the whole program.)
//
// Header-only; link what you use (fluxcal::fluxcal, fluxcal::file,
// fluxcal::device in CMake; fluxcal, fluxcal-file, fluxcal-device in
// pkg-config). The parts over libfluxcal-file (calibration files, exports,
// words) and libfluxcal-device are there when their headers are installed;
// a part whose library is not linked may be left uncalled: it is inline and
// costs nothing then.
#ifndef FLUXCAL_FLUXCAL_HPP
#define FLUXCAL_FLUXCAL_HPP

#include <cmath>
#include <cstddef>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fluxcal.h"
#if __has_include("file.h")
#include "file.h"
#define FLUXCAL_HPP_FILE 1
#endif
#if __has_include("device.h")
#include "device.h"
#define FLUXCAL_HPP_DEVICE 1
#endif

namespace fluxcal
{

// A failed call of libfluxcal or libfluxcal-file: status() is the
// fluxcal_status, what() the library's message (the key and the problem of
// a bad file, the file's name for one that cannot be read).
class error : public std::runtime_error
{
  public:
    explicit error(int status) : std::runtime_error(fluxcal_strerror(status)), status_(status)
    {
    }
    error(int status, const std::string &message) : std::runtime_error(message), status_(status)
    {
    }
    int status() const noexcept
    {
        return status_;
    }
    // "FLUXCAL_ERR_BAD_FILE"; nullptr for a status this library does not know
    const char *name() const noexcept
    {
        return fluxcal_status_name(status_);
    }

  private:
    int status_;
};

// A failed call of libfluxcal-device: status() is the fluxcal_device_status.
class device_error : public std::runtime_error
{
  public:
    device_error(int status, const std::string &message)
        : std::runtime_error(message), status_(status)
    {
    }
    int status() const noexcept
    {
        return status_;
    }

  private:
    int status_;
};

namespace detail
{

inline void check(int status)
{
    if (status != FLUXCAL_OK)
        throw error(status);
}

// A message buffer for the calls that explain themselves.
struct message {
    char text[1024] = "";
    std::string str() const
    {
        return text;
    }
};

inline int checked(int status, const message &why)
{
    if (status != FLUXCAL_OK)
        throw error(status, why.text[0] != '\0' ? why.str() : fluxcal_strerror(status));
    return status;
}

// The libraries' text in the caller's buffer, asked for twice when the
// first guess is short (file.h's convention).
template <class Call> std::string text(Call &&call)
{
    std::string out(256, '\0');
    std::size_t needed = 0;
    int status = call(&out[0], out.size(), &needed);
    if (status == FLUXCAL_ERR_BUFFER_TOO_SMALL) {
        out.assign(needed, '\0');
        status = call(&out[0], out.size(), &needed);
    }
    check(status);
    out.resize(needed > 0 ? needed - 1 : 0);
    return out;
}

// Workspace the core lays its objects out in, aligned as it asks.
class workspace
{
  public:
    explicit workspace(std::size_t bytes) : words_((bytes + sizeof(double) - 1) / sizeof(double))
    {
    }
    void *data() noexcept
    {
        return words_.data();
    }
    std::size_t size() const noexcept
    {
        return words_.size() * sizeof(double);
    }

  private:
    std::vector<double> words_;
};

} // namespace detail

class calibrate_result;

inline std::string version()
{
    return fluxcal_version_string();
}

#ifdef FLUXCAL_HPP_FILE
// The export formats' options (file.h), initialised to their defaults.
struct export_options : fluxcal_export_options {
    explicit export_options(const char *format_name = "json")
    {
        detail::check(fluxcal_export_options_init(this, FLUXCAL_EXPORT_OPTIONS_VERSION));
        format = format_name;
    }
};
#endif

// The options of fluxcal_calibrate() (calibrate.h), initialised to their
// defaults; set the fields, the columns included.
struct calibrate_options : fluxcal_calibrate_options {
    calibrate_options()
    {
        detail::check(fluxcal_calibrate_options_init(this, FLUXCAL_CALIBRATE_OPTIONS_VERSION));
    }
};

// A calibration (calibration.h): the record, with the list of the readings
// it set aside kept alive beside it. Copies are independent.
class calibration
{
  public:
    calibration()
    {
        detail::check(fluxcal_calibration_init(&record_, FLUXCAL_CALIBRATION_VERSION));
    }
    // A record filled elsewhere; its outliers, when listed, are copied.
    explicit calibration(const fluxcal_calibration &record) : record_(record)
    {
        if (record.outliers != nullptr)
            outliers_.assign(record.outliers, record.outliers + record.outliers_count);
        point_at_outliers();
    }
    calibration(const calibration &other) : record_(other.record_), outliers_(other.outliers_)
    {
        point_at_outliers();
    }
    calibration(calibration &&other) noexcept
        : record_(other.record_), outliers_(std::move(other.outliers_))
    {
        point_at_outliers();
    }
    calibration &operator=(calibration other) noexcept
    {
        record_ = other.record_;
        outliers_ = std::move(other.outliers_);
        point_at_outliers();
        return *this;
    }

#ifdef FLUXCAL_HPP_FILE
    // The calibration file's text (fluxcal_calibration_read), with the
    // outliers it lists. error FLUXCAL_ERR_BAD_FILE says what is wrong.
    static calibration read(std::string_view text)
    {
        calibration c;
        detail::message why;
        std::size_t count = 0;
        detail::checked(fluxcal_calibration_read(text.data(), text.size(), &c.record_, why.text,
                                                 sizeof why.text),
                        why);
        // as many as the file counts, and again only when it lists more
        c.outliers_.resize(c.record_.outliers_count);
        detail::check(fluxcal_calibration_read_outliers(
            text.data(), text.size(), c.outliers_.data(), c.outliers_.size(), &count));
        if (count > c.outliers_.size()) {
            c.outliers_.resize(count);
            detail::check(fluxcal_calibration_read_outliers(text.data(), text.size(),
                                                            c.outliers_.data(), count, &count));
        }
        c.outliers_.resize(count);
        c.point_at_outliers();
        return c;
    }

    // The file at path (fluxcal_calibration_load): its messages name it.
    // The readings it set aside are counted (record().outliers_count), not
    // listed; read() the file's text to list them.
    static calibration load(const std::string &path)
    {
        calibration c;
        detail::message why;
        detail::checked(
            fluxcal_calibration_load(path.c_str(), &c.record_, why.text, sizeof why.text), why);
        c.point_at_outliers();
        return c;
    }

    // The calibration file's text (fluxcal_calibration_write).
    std::string json() const
    {
        return detail::text([this](char *buffer, std::size_t size, std::size_t *needed) {
            return fluxcal_calibration_write(&record_, buffer, size, needed);
        });
    }

    // Write the calibration file to path, whole or not at all
    // (fluxcal_file_publish); an existing file only with replace.
    void save(const std::string &path, bool replace = false) const
    {
        std::string text = json();
        detail::message why;
        detail::checked(fluxcal_file_publish(path.c_str(), text.data(), text.size(),
                                             replace ? 1 : 0, nullptr, why.text, sizeof why.text),
                        why);
    }

    // The calibration in another tool's form (fluxcal_calibration_export);
    // error FLUXCAL_ERR_INVALID_ARGUMENT with the options' problem in words.
    std::string export_as(const fluxcal_export_options &options) const
    {
        std::string problem = detail::text([&options](char *b, std::size_t s, std::size_t *n) {
            return fluxcal_export_options_problem(&options, b, s, n);
        });
        if (!problem.empty())
            throw error(FLUXCAL_ERR_INVALID_ARGUMENT, problem);
        return detail::text([this, &options](char *b, std::size_t s, std::size_t *n) {
            return fluxcal_calibration_export(&record_, &options, b, s, n);
        });
    }
    std::string export_as(const char *format) const
    {
        return export_as(export_options(format));
    }

    // What the export cannot carry or its target will refuse, in words.
    std::vector<std::string> export_warnings(const fluxcal_export_options &options) const
    {
        std::vector<std::string> out;
        std::size_t count = fluxcal_export_warning_count(&record_, &options);
        for (std::size_t i = 0; i < count; i++)
            out.push_back(detail::text([&](char *b, std::size_t s, std::size_t *n) {
                return fluxcal_export_warning(&record_, &options, i, b, s, n);
            }));
        return out;
    }

    // The warnings every front end shows, in their order.
    std::vector<std::string> warnings() const
    {
        std::vector<std::string> out;
        std::size_t count = fluxcal_calibration_warning_count(&record_);
        for (std::size_t i = 0; i < count; i++)
            out.push_back(detail::text([&](char *b, std::size_t s, std::size_t *n) {
                return fluxcal_calibration_warning(&record_, i, nullptr, b, s, n);
            }));
        return out;
    }

#endif

    // 1 when correct() needs each reading's temperature (kind THERMAL).
    bool needs_temperature() const noexcept
    {
        return fluxcal_calibration_needs_temperature(&record_) != 0;
    }

    // n readings (3 each, nT) corrected into out (3 n; may be raw), with
    // each one's temperature for a THERMAL calibration and nullptr
    // otherwise (fluxcal_calibration_correct_n).
    void correct(std::size_t n, const double *raw_nT, const double *temperature_C,
                 double *out_nT) const
    {
        detail::check(fluxcal_calibration_correct_n(&record_, n, raw_nT, temperature_C, out_nT));
    }
    // The same for readings in a vector (3 each), without temperatures...
    std::vector<double> correct(const std::vector<double> &raw_nT) const
    {
        std::vector<double> out(raw_nT.size());
        correct(readings_in(raw_nT), raw_nT.data(), nullptr, out.data());
        return out;
    }
    // ... and with one temperature for each.
    std::vector<double> correct(const std::vector<double> &raw_nT,
                                const std::vector<double> &temperature_C) const
    {
        std::size_t n = readings_in(raw_nT);
        if (temperature_C.size() != n)
            throw error(FLUXCAL_ERR_INVALID_ARGUMENT, "one temperature for each reading");
        const double none = 0.0; // read for no reading: the column is given, and empty
        std::vector<double> out(raw_nT.size());
        correct(n, raw_nT.data(), n > 0 ? temperature_C.data() : &none, out.data());
        return out;
    }

    // An attitude-aided calibration's corrected field in NED
    // (fluxcal_calibration_to_ned): one attitude (qw qx qy qz) per reading...
    std::vector<double> to_ned(const std::vector<double> &body_nT,
                               const std::vector<double> &attitude_q) const
    {
        std::size_t n = readings_in(body_nT);
        if (attitude_q.size() != 4 * n)
            throw error(FLUXCAL_ERR_INVALID_ARGUMENT, "one attitude (4 numbers) for each reading");
        std::vector<double> out(body_nT.size());
        detail::check(fluxcal_calibration_to_ned(&record_, n, body_nT.data(), nullptr, n, nullptr,
                                                 attitude_q.data(), HUGE_VAL, out.data()));
        return out;
    }
    // ... or the readings' times and a track of attitudes on their clock,
    // NaN where it holds none.
    std::vector<double> to_ned(const std::vector<double> &body_nT,
                               const std::vector<double> &times_s,
                               const std::vector<double> &track_t_s,
                               const std::vector<double> &track_q, double max_gap_s) const
    {
        std::size_t n = readings_in(body_nT);
        if (times_s.size() != n || track_q.size() != 4 * track_t_s.size())
            throw error(FLUXCAL_ERR_INVALID_ARGUMENT,
                        "one time for each reading, one attitude for each track time");
        std::vector<double> out(body_nT.size());
        detail::check(fluxcal_calibration_to_ned(&record_, n, body_nT.data(), times_s.data(),
                                                 track_t_s.size(), track_t_s.data(), track_q.data(),
                                                 max_gap_s, out.data()));
        return out;
    }

    // This calibration with its figures on these readings
    // (fluxcal_calibration_evaluate): against the constant field_nT...
    calibration evaluated(const std::vector<double> &raw_nT, double field_nT) const
    {
        calibration out(*this);
        detail::check(fluxcal_calibration_evaluate(&out.record_, readings_in(raw_nT), raw_nT.data(),
                                                   nullptr, field_nT));
        return out;
    }
    // ... or each reading's reference magnitude.
    calibration evaluated(const std::vector<double> &raw_nT,
                          const std::vector<double> &reference_nT) const
    {
        calibration out(*this);
        std::size_t n = readings_in(raw_nT);
        if (reference_nT.size() != n)
            throw error(FLUXCAL_ERR_INVALID_ARGUMENT, "one reference for each reading");
        detail::check(
            fluxcal_calibration_evaluate(&out.record_, n, raw_nT.data(), reference_nT.data(), 0.0));
        return out;
    }

    // FLUXCAL_OK or why the record cannot correct readings, thrown.
    void check() const
    {
        detail::check(fluxcal_calibration_check(&record_));
    }

    const fluxcal_calibration &record() const noexcept
    {
        return record_;
    }
    const fluxcal_calibration *operator->() const noexcept
    {
        return &record_;
    }
    // For filling by hand (method MANUAL); outliers stay this object's.
    fluxcal_calibration &record() noexcept
    {
        return record_;
    }
    const std::vector<std::size_t> &outliers() const noexcept
    {
        return outliers_;
    }

  private:
    static std::size_t readings_in(const std::vector<double> &raw_nT)
    {
        if (raw_nT.size() % 3 != 0)
            throw error(FLUXCAL_ERR_INVALID_ARGUMENT, "readings come in threes (x, y, z)");
        return raw_nT.size() / 3;
    }
    // The record fluxcal_calibrate() filled, listing its outliers in list.
    calibration(const fluxcal_calibration &record, std::vector<std::size_t> list)
        : record_(record), outliers_(std::move(list))
    {
        outliers_.resize(record.outliers_count);
        point_at_outliers();
    }
    friend class calibrate_result;
    friend calibrate_result calibrate_full(const fluxcal_calibrate_options &, std::size_t,
                                           const double *, const double *);
    void point_at_outliers() noexcept
    {
        record_.outliers = outliers_.empty() ? nullptr : outliers_.data();
        if (!outliers_.empty())
            record_.outliers_count = outliers_.size();
    }

    fluxcal_calibration record_;
    std::vector<std::size_t> outliers_;
};

// fluxcal_calibrate()'s whole result: its version 4 result and the
// calibration it holds.
class calibrate_result
{
  public:
    // The version 4 result. Its record's outliers pointer is not kept:
    // calibration() lists them.
    const fluxcal_calibrate_result &result() const noexcept
    {
        return *result_;
    }
    const fluxcal::calibration &calibration() const noexcept
    {
        return calibration_;
    }

  private:
    friend calibrate_result calibrate_full(const fluxcal_calibrate_options &, std::size_t,
                                           const double *, const double *);
    calibrate_result(std::shared_ptr<fluxcal_calibrate_result> result,
                     fluxcal::calibration calibration)
        : result_(std::move(result)), calibration_(std::move(calibration))
    {
    }
    std::shared_ptr<fluxcal_calibrate_result> result_;
    fluxcal::calibration calibration_;
};

// fluxcal_calibrate() refused: what() is the refusal in words
// (fluxcal_calibrate_options_words or fluxcal_calibrate_refusal, with
// libfluxcal-file; the status's sentence
// without), result() what was tried (the parameters the attitudes leave
// undetermined, the model they would determine, ...).
class calibration_refused : public error
{
  public:
    calibration_refused(int status, const std::string &message,
                        std::shared_ptr<const fluxcal_calibrate_result> result)
        : error(status, message), result_(std::move(result))
    {
    }
    const fluxcal_calibrate_result &result() const noexcept
    {
        return *result_;
    }

  private:
    std::shared_ptr<const fluxcal_calibrate_result> result_;
};

// Calibrate from n readings (3 each, nT) and their per-sample reference
// (nullptr for none), the options' columns included: the same one call
// fluxcal-cli fit and Python's fit() make. The readings set aside are
// listed in the calibration.
inline calibrate_result calibrate_full(const fluxcal_calibrate_options &options, std::size_t n,
                                       const double *raw_nT, const double *reference_nT = nullptr)
{
    auto result = std::make_shared<fluxcal_calibrate_result>();
    std::vector<std::size_t> outliers(n);
    fluxcal_calibrate_options own = options;
    detail::check(fluxcal_calibrate_result_init(result.get(), FLUXCAL_CALIBRATE_RESULT_VERSION));
    own.outlier_indices = outliers.data();
    own.outlier_capacity = n;
    std::size_t bytes = fluxcal_calibrate_workspace_size_for(&own, n);
    if (bytes == SIZE_MAX)
        throw error(FLUXCAL_ERR_OUT_OF_MEMORY);
    detail::workspace space(bytes);
    int status =
        fluxcal_calibrate(&own, n, raw_nT, reference_nT, space.data(), space.size(), result.get());
    result->calibration.outliers = nullptr;
    if (status != FLUXCAL_OK) {
#ifdef FLUXCAL_HPP_FILE
        // the options' problem when they have one, else the result's
        std::string why = detail::text([&](char *b, std::size_t s, std::size_t *needed) {
            return fluxcal_calibrate_options_words(&own, reference_nT != nullptr, b, s, needed);
        });
        if (why.empty())
            why = detail::text([&](char *b, std::size_t s, std::size_t *needed) {
                return fluxcal_calibrate_refusal(result.get(), status, b, s, needed);
            });
#else
        std::string why = fluxcal_strerror(status);
#endif
        throw calibration_refused(status, why, result);
    }
    fluxcal::calibration made(result->calibration, std::move(outliers));
    return calibrate_result(std::move(result), std::move(made));
}

inline calibration calibrate(const fluxcal_calibrate_options &options, std::size_t n,
                             const double *raw_nT, const double *reference_nT = nullptr)
{
    return calibrate_full(options, n, raw_nT, reference_nT).calibration();
}

#ifdef FLUXCAL_HPP_DEVICE
// A device (device.h), closed when this goes.
class device
{
  public:
    // Readings in columns; each vector holds as many as were read (b_nT
    // three each). ref_nT and temperature_C hold NaN for a device without.
    struct block {
        std::vector<double> t_s, b_nT, ref_nT, temperature_C;
        std::size_t size() const noexcept
        {
            return t_s.size();
        }
    };

    explicit device(const std::string &uri, std::size_t count_hint = 0)
    {
        fluxcal_device_options options;
        fluxcal_device *opened = nullptr;
        detail::message why;
        fluxcal_device_options_init(&options, FLUXCAL_DEVICE_OPTIONS_VERSION);
        options.count_hint = count_hint;
        int status = fluxcal_device_open(uri.c_str(), &options, &opened, why.text, sizeof why.text);
        if (status != FLUXCAL_DEVICE_OK)
            throw device_error(status, why.str());
        handle_.reset(opened);
    }

    // Up to max readings into into (replacing what it held):
    // FLUXCAL_DEVICE_OK, FLUXCAL_DEVICE_TIMEOUT (none within timeout_ms) or
    // FLUXCAL_DEVICE_END. An error is thrown; the readings that came before
    // it stay in into.
    int read(std::size_t max, int timeout_ms, block &into)
    {
        fluxcal_device_columns columns;
        std::size_t got = 0;
        detail::message why;
        fluxcal_device_columns_init(&columns, FLUXCAL_DEVICE_COLUMNS_VERSION);
        into.t_s.resize(max);
        into.b_nT.resize(3 * max);
        into.ref_nT.resize(max);
        into.temperature_C.resize(max);
        columns.t_s = into.t_s.data();
        columns.b_nT = into.b_nT.data();
        columns.ref_nT = into.ref_nT.data();
        columns.temperature_C = into.temperature_C.data();
        int status = fluxcal_device_read_columns(handle_.get(), &columns, max, timeout_ms, &got,
                                                 why.text, sizeof why.text);
        into.t_s.resize(got);
        into.b_nT.resize(3 * got);
        into.ref_nT.resize(got);
        into.temperature_C.resize(got);
        if (status < 0)
            throw device_error(status, why.str());
        return status;
    }

    bool has_reference() const noexcept
    {
        return fluxcal_device_has_reference(handle_.get()) != 0;
    }
    bool has_temperature() const noexcept
    {
        return fluxcal_device_has_temperature(handle_.get()) != 0;
    }
    unsigned long long counter(int id) const noexcept
    {
        return fluxcal_device_counter(handle_.get(), id);
    }
    // "key: value" facts about the device and its run.
    std::vector<std::pair<std::string, std::string>> metadata() const
    {
        std::vector<std::pair<std::string, std::string>> out;
        const char *key, *value;
        for (std::size_t i = 0; fluxcal_device_metadata(handle_.get(), i, &key, &value); i++)
            out.emplace_back(key, value);
        return out;
    }
    // The devices the back-ends can see: URI and description.
    static std::vector<std::pair<std::string, std::string>> enumerate()
    {
        std::vector<std::pair<std::string, std::string>> out;
        fluxcal_device_enumerate(
            [](void *context, const char *uri, const char *description) {
                static_cast<std::vector<std::pair<std::string, std::string>> *>(context)
                    ->emplace_back(uri, description);
            },
            &out);
        return out;
    }
    fluxcal_device *handle() const noexcept
    {
        return handle_.get();
    }

  private:
    struct closer {
        void operator()(fluxcal_device *d) const noexcept
        {
            fluxcal_device_close(d);
        }
    };
    std::unique_ptr<fluxcal_device, closer> handle_;
};
#endif

// The simulator (sim.h) in a workspace of its own.
class sim
{
  public:
    struct block {
        std::vector<double> raw_nT, reference_nT, t_s, true_nT, temperature_C;
        std::size_t size() const noexcept
        {
            return t_s.size();
        }
    };

    explicit sim(const fluxcal_sim_options &options) : space_(fluxcal_sim_workspace_size())
    {
        detail::check(fluxcal_sim_init(space_.data(), space_.size(), &options, &sim_));
    }
    sim(const sim &) = delete;
    sim &operator=(const sim &) = delete;

    // Up to n more samples into into (replacing what it held); how many.
    std::size_t read(std::size_t n, block &into)
    {
        fluxcal_sim_columns columns;
        std::size_t got = 0;
        detail::check(fluxcal_sim_columns_init(&columns, FLUXCAL_SIM_COLUMNS_VERSION));
        into.raw_nT.resize(3 * n);
        into.reference_nT.resize(n);
        into.t_s.resize(n);
        into.true_nT.resize(3 * n);
        into.temperature_C.resize(n);
        columns.raw_nT = into.raw_nT.data();
        columns.reference_nT = into.reference_nT.data();
        columns.t_s = into.t_s.data();
        columns.true_nT = into.true_nT.data();
        columns.temperature_C = into.temperature_C.data();
        detail::check(fluxcal_sim_read_columns(sim_, n, &columns, &got));
        into.raw_nT.resize(3 * got);
        into.reference_nT.resize(got);
        into.t_s.resize(got);
        into.true_nT.resize(3 * got);
        into.temperature_C.resize(got);
        return got;
    }

  private:
    detail::workspace space_;
    fluxcal_sim *sim_ = nullptr;
};

// The online filter (ekf.h) in a workspace of its own.
class ekf
{
  public:
    explicit ekf(const fluxcal_ekf_options &options) : space_(fluxcal_ekf_workspace_size())
    {
        detail::check(fluxcal_ekf_init(space_.data(), space_.size(), &options, &ekf_));
    }
    ekf(const ekf &) = delete;
    ekf &operator=(const ekf &) = delete;

    // One reading with its reference (nullptr: the constant field). A
    // refused reading is no error: its status comes back (FLUXCAL_ERR_GATED,
    // ...) and the filter is as it was.
    int update(const double raw_nT[3], const double *reference_nT = nullptr) noexcept
    {
        return fluxcal_ekf_update(ekf_, raw_nT, reference_nT);
    }
    // n readings; how many were looked at.
    std::size_t update(std::size_t n, const double *raw_nT, const double *reference_nT = nullptr)
    {
        std::size_t processed = 0;
        detail::check(fluxcal_ekf_update_n(ekf_, n, raw_nT, reference_nT, &processed));
        return processed;
    }
    fluxcal_params estimate() const
    {
        fluxcal_params params;
        detail::check(fluxcal_ekf_estimate(ekf_, &params));
        return params;
    }
    std::vector<double> covariance() const
    {
        std::vector<double> out(81);
        detail::check(fluxcal_ekf_covariance(ekf_, out.data()));
        return out;
    }
    fluxcal_ekf_stats stats() const
    {
        fluxcal_ekf_stats stats;
        detail::check(fluxcal_ekf_stats_init(&stats, FLUXCAL_EKF_STATS_VERSION));
        detail::check(fluxcal_ekf_get_stats(ekf_, &stats));
        return stats;
    }
    std::size_t count() const noexcept
    {
        return fluxcal_ekf_count(ekf_);
    }
    // The estimate as a calibration (fluxcal_ekf_calibration); its figures
    // wait for calibration::evaluated() on readings.
    fluxcal::calibration calibration() const
    {
        fluxcal_calibration record;
        detail::check(fluxcal_calibration_init(&record, FLUXCAL_CALIBRATION_VERSION));
        detail::check(fluxcal_ekf_calibration(ekf_, &record));
        return fluxcal::calibration(record);
    }

  private:
    detail::workspace space_;
    fluxcal_ekf *ekf_ = nullptr;
};

} // namespace fluxcal

#endif
