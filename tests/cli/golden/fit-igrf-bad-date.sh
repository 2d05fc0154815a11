# golden case (tests/cli/golden.sh)
samples s.csv
fluxcal-cli fit s.csv --field igrf:52.5,13.4,0,2031-01-01
