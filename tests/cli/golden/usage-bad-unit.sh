# golden case (tests/cli/golden.sh)
samples s.csv seed=2,count=20
fluxcal-cli fit s.csv --unit kG
