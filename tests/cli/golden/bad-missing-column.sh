# golden case (tests/cli/golden.sh)
{ echo 'bx,by,t'; rows 20; } > m.csv
fluxcal-cli fit m.csv --output cal.json
