# golden case (tests/cli/golden.sh)
# A header wider than 64 columns with an error after them (once leaked the
# grown field array; the sanitized build catches a leak here).
{ printf 'bx,by,bz'; for i in $(seq 62); do printf ',c%d' $i; done; printf ',"x,d1,d2\n'; } > s.csv
fluxcal-cli fit s.csv --field 50000
