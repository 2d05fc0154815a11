# golden case (tests/cli/golden.sh)
samples s.csv
calibration cal.json
sed -i 's/fluxcal-calibration/something-else/' cal.json
fluxcal-cli apply --cal cal.json s.csv --output c.csv
