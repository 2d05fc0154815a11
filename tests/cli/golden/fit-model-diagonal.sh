# golden case (tests/cli/golden.sh)
samples s.csv
fluxcal-cli fit s.csv --field 50000 --model diagonal --json
