# golden case (tests/cli/golden.sh)
{ echo 'bx,by,bz'; rows 20; echo '1,5,2,5,3,5'; } > t.csv
fluxcal-cli fit t.csv --output cal.json
