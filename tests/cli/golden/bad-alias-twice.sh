# golden case (tests/cli/golden.sh)
{ echo "x,bx,by,bz"; rows 20 | sed "s/^/1,/"; } > a.csv
fluxcal-cli fit a.csv
