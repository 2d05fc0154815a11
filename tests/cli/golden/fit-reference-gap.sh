# golden case (tests/cli/golden.sh): a 20 s gap in the log
samples r.csv seed=4,count=600,ref=0.1,drift=100
split_reference r.csv fg.csv log.csv 10 && rm r.csv
awk -F, 'NR == 1 || $1 < 20 || $1 > 40' log.csv > gap.csv
fluxcal-cli fit fg.csv --reference gap.csv --json
