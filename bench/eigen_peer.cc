// SPDX-License-Identifier: GPL-3.0-or-later
// The reference for fluxcal's batch fit speed: a plain algebraic ellipsoid
// fit in C++ with Eigen, as a peer would write it (one least-squares solve
// on the quadric y^T Q y + g^T y = 1 in centred, scaled coordinates; no
// covariance, no coverage, no observability verdict, no outliers), timed
// in the same run as fluxcal_fit() (robust, the default) and
// fluxcal_calibrate() on the same simulated readings. Three ways to solve
// the least squares; the fastest is the peer.
//
// usage: bench_eigen_peer      one line per size and method
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include <Eigen/Dense>

extern "C" {
#include <fluxcal/fluxcal.h>
}

namespace
{

using Clock = std::chrono::steady_clock;

std::vector<double> simulate(size_t n)
{
    std::vector<double> raw(3 * n);
    std::vector<double> ws(1024);
    fluxcal_sim_options o;
    fluxcal_sim *sim;
    size_t got = 0;
    fluxcal_sim_options_init(&o, FLUXCAL_SIM_OPTIONS_VERSION);
    o.count = n;
    if (fluxcal_sim_init(ws.data(), ws.size() * sizeof(double), &o, &sim) != FLUXCAL_OK ||
        fluxcal_sim_read(sim, n, raw.data(), nullptr, nullptr, nullptr, &got) != FLUXCAL_OK ||
        got != n) {
        std::fprintf(stderr, "bench_eigen_peer: simulation failed\n");
        std::exit(1);
    }
    return raw;
}

enum class Solver { HouseholderQr, ColPivQr, NormalLlt };

// The centre of the fitted ellipsoid, so the compiler cannot drop the work.
Eigen::Vector3d ellipsoid_fit(const double *raw, size_t n, Solver solver)
{
    Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>> b(
        raw, (Eigen::Index)n, 3);
    Eigen::RowVector3d mean = b.colwise().mean();
    double spread = std::sqrt((b.rowwise() - mean).squaredNorm() / (double)n);
    Eigen::MatrixXd d((Eigen::Index)n, 9);
    for (Eigen::Index k = 0; k < (Eigen::Index)n; k++) {
        Eigen::RowVector3d y = (b.row(k) - mean) / spread;
        d.row(k) << y(0) * y(0), y(1) * y(1), y(2) * y(2), 2 * y(0) * y(1), 2 * y(0) * y(2),
            2 * y(1) * y(2), y(0), y(1), y(2);
    }
    Eigen::VectorXd ones = Eigen::VectorXd::Ones((Eigen::Index)n);
    Eigen::Matrix<double, 9, 1> theta;
    switch (solver) {
    case Solver::HouseholderQr:
        theta = d.householderQr().solve(ones);
        break;
    case Solver::ColPivQr:
        theta = d.colPivHouseholderQr().solve(ones);
        break;
    case Solver::NormalLlt:
        theta = (d.transpose() * d).llt().solve(d.transpose() * ones);
        break;
    }
    Eigen::Matrix3d q;
    q << theta(0), theta(3), theta(4), theta(3), theta(1), theta(5), theta(4), theta(5), theta(2);
    Eigen::Vector3d centre = -0.5 * q.ldlt().solve(theta.tail<3>());
    return centre * spread + mean.transpose();
}

template <typename F> double seconds_per_call(F &&call, int reps, int rounds)
{
    double best = 1e300;
    for (int r = 0; r < rounds; r++) {
        auto t0 = Clock::now();
        for (int i = 0; i < reps; i++)
            call();
        double t = std::chrono::duration<double>(Clock::now() - t0).count() / reps;
        best = std::min(best, t);
    }
    return best;
}

double sink = 0.0;

} // namespace

int main()
{
    std::vector<double> fit_ws(fluxcal_fit_workspace_size() / sizeof(double) + 1);
    std::vector<double> cal_ws(fluxcal_calibrate_workspace_size() / sizeof(double) + 1);
    const size_t sizes[] = {80, 100000};
    for (size_t n : sizes) {
        std::vector<double> raw = simulate(n);
        int reps = n <= 1000 ? 2000 : 20, rounds = n <= 1000 ? 15 : 7;
        auto peer = [&](Solver s) {
            return seconds_per_call([&] { sink += ellipsoid_fit(raw.data(), n, s)(0); }, reps,
                                    rounds);
        };
        auto fit = [&] {
            fluxcal_fit_options o;
            fluxcal_fit_result r;
            fluxcal_fit_options_init(&o, FLUXCAL_FIT_OPTIONS_VERSION);
            o.field_nT = 50000.0;
            fluxcal_fit_result_init(&r, FLUXCAL_FIT_RESULT_VERSION);
            if (fluxcal_fit(&o, n, raw.data(), nullptr, fit_ws.data(),
                            fit_ws.size() * sizeof(double), &r) != FLUXCAL_OK)
                std::exit(1);
            sink += r.params.bias_nT[0];
        };
        auto calibrate = [&] {
            fluxcal_calibrate_options o;
            fluxcal_calibrate_result r;
            fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
            o.field_nT = 50000.0;
            fluxcal_calibrate_result_init(&r, FLUXCAL_CALIBRATE_RESULT_VERSION);
            if (fluxcal_calibrate(&o, n, raw.data(), nullptr, cal_ws.data(),
                                  cal_ws.size() * sizeof(double), &r) != FLUXCAL_OK)
                std::exit(1);
            sink += r.params.bias_nT[0];
        };
        double qr = peer(Solver::HouseholderQr), colpiv = peer(Solver::ColPivQr);
        double normal = peer(Solver::NormalLlt);
        double best = std::min(qr, std::min(colpiv, normal));
        double t_fit = seconds_per_call(fit, reps, rounds);
        double t_cal = seconds_per_call(calibrate, reps, rounds);
        std::printf("n = %zu: Eigen householderQr %.3g us, colPivHouseholderQr %.3g us, normal "
                    "equations + LLT %.3g us (%.3g ns/sample for the fastest)\n",
                    n, 1e6 * qr, 1e6 * colpiv, 1e6 * normal, 1e9 * best / (double)n);
        std::printf("  fluxcal_fit (robust, default) %.3g us = %.2fx the fastest peer; "
                    "fluxcal_calibrate %.3g us = %.2fx\n",
                    1e6 * t_fit, t_fit / best, 1e6 * t_cal, t_cal / best);
    }
    return sink == 0.12345 ? 1 : 0;
}
