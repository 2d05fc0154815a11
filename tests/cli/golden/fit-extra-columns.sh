# golden case (tests/cli/golden.sh)
{ echo 'id,bz,temperature,by,bx'; rows 40 | awk -F, '{print "s" NR "," $3 ",21.5," $2 "," $1}'; } > x.csv
fluxcal-cli fit x.csv --field 50000
