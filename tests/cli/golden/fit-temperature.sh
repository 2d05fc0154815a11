# golden case (tests/cli/golden.sh): a sweep from 10 to 40 degC
sweep s.csv
fluxcal-cli fit s.csv --field 50000 --output cal.json
