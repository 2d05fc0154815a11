# golden case (tests/cli/golden.sh)
printf "{}\n" > cal.json
fluxcal-cli export --cal cal.json --format px4
