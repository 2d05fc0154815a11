# golden case (tests/cli/golden.sh)
{ echo 'bx,by,bz,by'; rows 20 | sed 's/$/,1/'; } > d.csv
fluxcal-cli fit d.csv --output cal.json
