# golden case (tests/cli/golden.sh): a first line of five numbers is data whose layout
# fluxcal cannot guess: refused, naming --columns
rows 20 | sed 's/$/,1,2/' > n.csv
fluxcal-cli fit n.csv --output cal.json
