# golden case (tests/cli/golden.sh)
samples r.csv seed=4,count=200,ref=0.1
split_reference r.csv fg.csv log.csv
printf "t,ref\n0,50000\n1,fifty\n" > text.csv
fluxcal-cli fit fg.csv --reference text.csv
