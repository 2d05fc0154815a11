# golden case (tests/cli/golden.sh)
head -c 300 /dev/zero | tr '\000' '\001' > t.csv
fluxcal-cli fit t.csv --output cal.json
