# golden case (tests/cli/golden.sh)
samples r.csv seed=4,count=200,ref=0.1
split_reference r.csv fg.csv log.csv
printf "t,ref\n0,50000\n2,50001\n1.5,50002\n" > unordered.csv
fluxcal-cli fit fg.csv --reference unordered.csv --output cal.json
