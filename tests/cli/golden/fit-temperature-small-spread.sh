# golden case (tests/cli/golden.sh): 0.3 K of spread: the nine stand
sweep s.csv 24.9 25.2
fluxcal-cli fit s.csv --field 50000
