# golden case (tests/cli/golden.sh)
samples s.csv
calibration cal.json
ln s.csv same.csv
fluxcal-cli apply --cal cal.json s.csv --output same.csv --force
