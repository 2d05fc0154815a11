# golden case (tests/cli/golden.sh)
{ echo 'bx,by,bz'; rows 20; echo '0x1p4,2,3'; } > t.csv
fluxcal-cli fit t.csv --output cal.json
