# golden case (tests/cli/golden.sh)
sweep s.csv
fluxcal-cli fit s.csv --field 50000 --output cal.json > /dev/null
fluxcal-cli export --cal cal.json --format px4
