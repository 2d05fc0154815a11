# golden case (tests/cli/golden.sh)
rows 20 > n.csv
fluxcal-cli fit n.csv --output cal.json
