# golden case (tests/cli/golden.sh)
samples s.csv seed=5,ref=0.1
fluxcal-cli fit s.csv
