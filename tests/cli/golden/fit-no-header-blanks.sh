# golden case (tests/cli/golden.sh)
samples s.csv seed=6,count=60
grep -v "^#" s.csv | tail -n +2 | awk -F, '{print $2, $3, $4}' > raw.txt
fluxcal-cli fit raw.txt --no-header --field 50000 --json
