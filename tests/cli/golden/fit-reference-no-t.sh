# golden case (tests/cli/golden.sh)
samples r.csv seed=4,count=200,ref=0.1
split_reference r.csv fg.csv log.csv
cut -d, -f2- fg.csv > no-t.csv
fluxcal-cli fit no-t.csv --reference log.csv
