# golden case (tests/cli/golden.sh)
samples s.csv
{ printf '\357\273\277'; sed 's/$/\r/' s.csv; } > dos.csv
fluxcal-cli fit dos.csv --field 50000
