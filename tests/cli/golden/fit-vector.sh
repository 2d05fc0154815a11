# golden case (tests/cli/golden.sh): a coil facility's applied fields
coil c.csv
fluxcal-cli fit c.csv --output cal.json
