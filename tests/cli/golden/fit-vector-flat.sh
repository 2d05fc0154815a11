# golden case (tests/cli/golden.sh)
coil c.csv 60 flat
fluxcal-cli fit c.csv --output cal.json
