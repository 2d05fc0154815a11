# golden case (tests/cli/golden.sh)
samples s.csv
fluxcal-cli apply s.csv
