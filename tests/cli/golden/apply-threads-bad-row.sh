# golden case (tests/cli/golden.sh)
# A bad row far into a file read by four threads in many chunks: named by
# its line as one thread names it, and standard output has every row before
# it, the same as one thread's.
calibration cal.json
{ echo 'bx,by,bz'; rows 30000; echo '1,2,x'; rows 5; } > t.csv
fluxcal-cli apply --cal cal.json t.csv --threads 1 > one.csv || true
fluxcal-cli apply --cal cal.json t.csv --threads 4 > four.csv; s=$?; cmp four.csv one.csv && wc -l < four.csv; exit $s
