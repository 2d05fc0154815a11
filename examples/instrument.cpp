// SPDX-License-Identifier: GPL-3.0-or-later
// examples/instrument.c in C++17, through include/fluxcal/fluxcal.hpp: the
// same arguments, the same output, every failure an exception with the
// library's message.
//
//   instrument_cpp URI CALIBRATION.json [COUNT]
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include <fluxcal/fluxcal.hpp>

int main(int argc, char **argv)
{
    if (argc < 3) {
        std::fprintf(stderr, "usage: %s URI CALIBRATION.json [COUNT]\n", argv[0]);
        return 2;
    }
    std::size_t wanted = argc > 3 ? std::strtoul(argv[3], nullptr, 10) : 0, seen = 0;
    try {
        fluxcal::calibration cal = fluxcal::calibration::load(argv[2]);
        for (const std::string &warning : cal.warnings())
            std::fprintf(stderr, "instrument: warning: %s\n", warning.c_str());
        fluxcal::device device(argv[1], wanted);
        if (cal.needs_temperature() && !device.has_temperature()) {
            std::fprintf(stderr,
                         "instrument: %s has temperature terms (around %g degC); %s reports no "
                         "temperature\n",
                         argv[2], cal->t0_C, argv[1]);
            return 1;
        }
        std::printf("t,bx,by,bz%s\n", device.has_temperature() ? ",temp" : "");
        fluxcal::device::block block;
        for (;;) {
            std::size_t want = 256;
            if (wanted > 0 && wanted - seen < want)
                want = wanted - seen;
            if (want == 0)
                break;
            int status = device.read(want, 1000, block);
            std::vector<double> corrected = cal.needs_temperature()
                                                ? cal.correct(block.b_nT, block.temperature_C)
                                                : cal.correct(block.b_nT);
            for (std::size_t k = 0; k < block.size(); k++) {
                const double *b = &corrected[3 * k];
                std::printf("%.17g,%.17g,%.17g,%.17g", block.t_s[k], b[0], b[1], b[2]);
                if (device.has_temperature())
                    std::printf(",%.17g", block.temperature_C[k]);
                std::putchar('\n');
            }
            seen += block.size();
            if (status == FLUXCAL_DEVICE_END)
                break;
        }
    } catch (const fluxcal::error &e) {
        std::fprintf(stderr, "instrument: %s (%s)\n", e.what(), e.name() ? e.name() : "?");
        return 1;
    } catch (const fluxcal::device_error &e) {
        std::fprintf(stderr, "instrument: %s\n", e.what());
        return 1;
    }
    if (std::fflush(stdout) != 0) {
        std::perror("instrument: standard output");
        return 1;
    }
    return 0;
}
