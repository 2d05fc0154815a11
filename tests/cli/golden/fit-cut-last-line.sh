# golden case (tests/cli/golden.sh): a recording whose last line has no line end (a
# logger stopped mid-line) is read without that line, which is named; --strict refuses
fluxcal-cli acquire --device sim:seed=3,count=60 --output full.csv --quiet
head -c -9 full.csv > cut.csv
fluxcal-cli fit cut.csv --field 50000 --output cal.json; echo "exit $?"; fluxcal-cli fit cut.csv --field 50000 --strict --output strict.json
