# golden case (tests/cli/golden.sh)
: > empty.csv
fluxcal-cli fit empty.csv --output cal.json
