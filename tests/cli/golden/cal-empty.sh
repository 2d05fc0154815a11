# golden case (tests/cli/golden.sh)
samples s.csv
: > cal.json
fluxcal-cli apply --cal cal.json s.csv --output c.csv
