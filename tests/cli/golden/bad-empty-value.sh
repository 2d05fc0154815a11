# golden case (tests/cli/golden.sh)
{ echo 'bx,by,bz'; rows 20; echo '1,,3'; } > t.csv
fluxcal-cli fit t.csv --output cal.json
