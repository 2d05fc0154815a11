# golden case (tests/cli/golden.sh)
samples s.csv
calibration cal.json
sed -i 's/"version": 1,/"version": 1, "version": 1,/' cal.json
fluxcal-cli apply --cal cal.json s.csv --output c.csv
