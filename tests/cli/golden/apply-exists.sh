# golden case (tests/cli/golden.sh)
samples s.csv
calibration cal.json
echo keep > c.csv
fluxcal-cli apply --cal cal.json s.csv --output c.csv
