# golden case (tests/cli/golden.sh): four numbers a row without a header: t,x,y,z, or
# x,y,z,ref when the fourth is the modulus of the three
rows 20 | awk -F, '{printf "%d,%s\n", NR, $0}' > t.csv
rows 20 | awk -F, '{printf "%s,%.3f\n", $0, sqrt(($1-50)^2+($2+20)^2+($3-80)^2)}' > r.csv
fluxcal-cli fit t.csv --field 50000 --json > /dev/null; fluxcal-cli fit r.csv --json | grep '"reference"'
