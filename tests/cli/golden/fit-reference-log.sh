# golden case (tests/cli/golden.sh)
samples r.csv seed=4,count=600,ref=0.1,drift=100
split_reference r.csv fg.csv log.csv 10 0.7 && rm r.csv
fluxcal-cli fit fg.csv --reference log.csv --reference-offset -0.7 --output cal.json
