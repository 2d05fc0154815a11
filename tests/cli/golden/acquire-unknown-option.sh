# golden case (tests/cli/golden.sh)
fluxcal-cli acquire --device sim:colour=red --output s.csv
