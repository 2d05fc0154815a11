# golden case (tests/cli/golden.sh)
coil c.csv 60 mirror
fluxcal-cli fit c.csv --output cal.json
