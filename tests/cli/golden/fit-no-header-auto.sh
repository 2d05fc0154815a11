# golden case (tests/cli/golden.sh): a file without a header whose rows are three
# numbers is read as x,y,z without --no-header, and the summary says so
rows 20 > n.csv
fluxcal-cli fit n.csv --output cal.json
