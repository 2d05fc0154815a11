# golden case (tests/cli/golden.sh)
samples s.csv
fluxcal-cli fit s.csv --field igrf:52.52,13.405,0.034 --output cal.json
