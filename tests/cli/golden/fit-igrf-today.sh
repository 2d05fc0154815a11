# golden case (tests/cli/golden.sh): no acquisition date in the file, so today (SOURCE_DATE_EPOCH)
samples s.csv
grep -v "^# acquired" s.csv > t.csv && rm s.csv
fluxcal-cli fit t.csv --field igrf:-33.9,18.4,0.1 --field-sigma 40 --json
