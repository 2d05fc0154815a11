# golden case (tests/cli/golden.sh)
coil c.csv
cut -d, -f1-5 c.csv > no-z.csv
fluxcal-cli fit no-z.csv
