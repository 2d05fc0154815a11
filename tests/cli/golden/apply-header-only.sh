# golden case (tests/cli/golden.sh)
calibration cal.json
echo 'bx,by,bz' > h.csv
fluxcal-cli apply --cal cal.json h.csv --output c.csv
