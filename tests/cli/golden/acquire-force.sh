# golden case (tests/cli/golden.sh)
echo old > s.csv
fluxcal-cli acquire --device sim:count=10 --output s.csv --force --quiet
