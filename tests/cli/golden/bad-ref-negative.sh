# golden case (tests/cli/golden.sh)
{ echo 'bx,by,bz,ref'; rows 20 | sed 's/$/,50000/'; echo '1,2,3,-50000'; } > t.csv
fluxcal-cli fit t.csv --output cal.json
