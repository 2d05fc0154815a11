# golden case (tests/cli/golden.sh)
{ echo 'bx,by,bz'; rows 6; } > few.csv
fluxcal-cli fit few.csv --field 50000 --output cal.json
