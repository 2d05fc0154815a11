# golden case (tests/cli/golden.sh)
calibration cal.json
{ echo 'bx,by,bz'; rows 20; } > t.csv
fluxcal-cli apply --cal cal.json t.csv --threads 9
