# golden case (tests/cli/golden.sh)
fluxcal-cli acquire --device sim --count 3 --quiet
