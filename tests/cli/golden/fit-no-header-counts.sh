# golden case (tests/cli/golden.sh)
rows 30 > r.csv
fluxcal-cli fit r.csv --no-header
