# golden case (tests/cli/golden.sh)
samples s.csv
fluxcal-cli fit s.csv --field igrf:91,13.4
