# golden case (tests/cli/golden.sh)
samples s.csv seed=6,count=60
grep -v "^#" s.csv | tail -n +2 | awk -F, '{print $1 "\t" $3 "\t" $2 "\t" $4}' > raw.tsv
fluxcal-cli fit raw.tsv --no-header --columns tyxz --field 50000 --json
