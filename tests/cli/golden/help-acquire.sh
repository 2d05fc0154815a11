# golden case (tests/cli/golden.sh)
fluxcal-cli acquire --help
