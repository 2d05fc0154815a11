# golden case (tests/cli/golden.sh)
samples s.csv
LC_ALL=de_DE.UTF-8 fluxcal-cli fit s.csv --field 50000 --json
