# golden case (tests/cli/golden.sh)
samples s.csv
fluxcal-cli apply --cal nothere.json s.csv --output c.csv
