# golden case (tests/cli/golden.sh)
{ echo 'bx,by,bz,note'; rows 20 | sed 's/$/,ok/'; echo '1,2,3,"open'; } > t.csv
fluxcal-cli fit t.csv --output cal.json
