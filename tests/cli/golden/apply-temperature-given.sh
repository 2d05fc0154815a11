# golden case (tests/cli/golden.sh)
sweep s.csv
fluxcal-cli fit s.csv --field 50000 --output cal.json > /dev/null
cut -d, -f1-3 s.csv | head -4 > no-temp.csv
fluxcal-cli apply --cal cal.json no-temp.csv --temperature 31.5
