# golden case (tests/cli/golden.sh)
echo 't,bx,by,bz' > h.csv
fluxcal-cli fit h.csv --output cal.json
