# golden case (tests/cli/golden.sh)
calibration cal.json
fluxcal-cli export --cal cal.json --format json --instance 1
