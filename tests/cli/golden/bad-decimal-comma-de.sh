# golden case (tests/cli/golden.sh)
{ echo 'bx,by,bz'; rows 20; echo '"1,5",2,3'; } > t.csv
LC_ALL=de_DE.UTF-8 fluxcal-cli fit t.csv --output cal.json
