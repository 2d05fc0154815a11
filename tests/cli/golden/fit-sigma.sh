# golden case (tests/cli/golden.sh)
samples s.csv seed=9,noise=5
fluxcal-cli fit s.csv --field 50000 --sigma 1
