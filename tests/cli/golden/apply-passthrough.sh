# golden case (tests/cli/golden.sh)
calibration cal.json
{ echo '# from a logger'; echo 'id,bz,temperature,by,bx,note'; rows 4 | awk -F, '{print "s" NR "," $3 ",21.5," $2 "," $1 ",\"a, b\""}'; echo '# end'; } > x.csv
fluxcal-cli apply --cal cal.json x.csv
