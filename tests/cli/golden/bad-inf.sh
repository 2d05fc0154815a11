# golden case (tests/cli/golden.sh)
{ echo 'bx,by,bz'; rows 3; echo '-inf,1,3'; rows 20; } > t.csv
fluxcal-cli fit t.csv --output cal.json
