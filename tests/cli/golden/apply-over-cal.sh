# golden case (tests/cli/golden.sh)
samples s.csv
calibration cal.json
fluxcal-cli apply --cal cal.json s.csv --output cal.json --force
