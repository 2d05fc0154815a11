# golden case (tests/cli/golden.sh)
samples r.csv seed=4,count=200,ref=0.1
split_reference r.csv fg.csv log.csv
tail -n +2 log.csv > no-header.csv
fluxcal-cli fit fg.csv --reference no-header.csv
