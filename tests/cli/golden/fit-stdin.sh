# golden case (tests/cli/golden.sh)
samples s.csv
fluxcal-cli fit --field 50000 < s.csv
