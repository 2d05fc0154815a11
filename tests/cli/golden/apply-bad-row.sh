# golden case (tests/cli/golden.sh)
calibration cal.json
{ echo 'bx,by,bz'; rows 20; echo '1,2,x'; rows 5; } > t.csv
fluxcal-cli apply --cal cal.json t.csv --output c.csv
