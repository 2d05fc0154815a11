# golden case (tests/cli/golden.sh)
sweep s.csv
sed -i "5s/,[0-9.]*\$/,warm/" s.csv
fluxcal-cli fit s.csv --field 50000
