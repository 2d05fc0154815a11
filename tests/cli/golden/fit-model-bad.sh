# golden case (tests/cli/golden.sh)
samples s.csv
fluxcal-cli fit s.csv --model ellipsoid
