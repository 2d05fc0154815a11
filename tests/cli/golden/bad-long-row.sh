# golden case (tests/cli/golden.sh)
{ echo 'bx,by,bz'; rows 20; echo '1,2,3,4'; } > t.csv
fluxcal-cli fit t.csv --output cal.json
