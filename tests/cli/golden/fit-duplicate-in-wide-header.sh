# golden case (tests/cli/golden.sh)
# 120000 columns, one name given twice far apart: found by sorting (the
# scan in order took minutes), reported as the scan would.
awk 'BEGIN { printf "bx,by,bz"; for (i = 0; i < 120000; i++) printf ",c%d", i; print ",c5" }' > s.csv
fluxcal-cli fit s.csv --field 50000
