# golden case (tests/cli/golden.sh)
fluxcal-cli acquire --device sim --count 2.5 --output s.csv
