# golden case (tests/cli/golden.sh)
samples s.csv
printf '{\n  "format": "fluxcal-calibration",\n  "version": 1,\n  "scale": [1, 1 1]\n}\n' > cal.json
fluxcal-cli apply --cal cal.json s.csv --output c.csv
