# golden case (tests/cli/golden.sh)
samples s.csv
echo '[1, 2, 3]' > cal.json
fluxcal-cli apply --cal cal.json s.csv --output c.csv
