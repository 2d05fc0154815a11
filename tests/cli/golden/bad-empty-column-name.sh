# golden case (tests/cli/golden.sh)
{ echo 'bx,,bz'; rows 20; } > e.csv
fluxcal-cli fit e.csv --output cal.json
