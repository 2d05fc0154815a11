# golden case (tests/cli/golden.sh)
coil c.csv
fluxcal-cli fit c.csv --field 50000
