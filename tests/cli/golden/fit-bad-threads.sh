# golden case (tests/cli/golden.sh)
{ echo 'bx,by,bz'; rows 20; } > t.csv
fluxcal-cli fit t.csv --field 50000 --threads 1.5
