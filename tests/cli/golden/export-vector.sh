# golden case (tests/cli/golden.sh)
coil c.csv
fluxcal-cli fit c.csv --output cal.json > /dev/null
fluxcal-cli export --cal cal.json --format json
