# golden case (tests/cli/golden.sh)
samples s.csv
calibration cal.json
grep -v '"method"' cal.json > c2.json
fluxcal-cli apply --cal c2.json s.csv --output c.csv
