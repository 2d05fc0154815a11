# golden case (tests/cli/golden.sh)
fluxcal-cli acquire --device sim:noise=loud --output s.csv
