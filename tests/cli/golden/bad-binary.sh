# golden case (tests/cli/golden.sh)
{ echo 'bx,by,bz'; rows 20; printf '\000\377\022garbage\001\n'; } > t.csv
fluxcal-cli fit t.csv --output cal.json
