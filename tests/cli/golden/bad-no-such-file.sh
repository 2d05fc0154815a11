# golden case (tests/cli/golden.sh)
fluxcal-cli fit missing.csv --field 50000
