# golden case (tests/cli/golden.sh)
samples s.csv
printf '{"format": "fluxcal-calibration", "version": 1, "bias_nT": [1, 2, 3], "scale": [1, 1, 1], "nonorthogonality_deg": [0, 0, 0]}\n' > cal.json
fluxcal-cli apply --cal cal.json s.csv --output c.csv
