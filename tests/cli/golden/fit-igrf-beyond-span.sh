# golden case (tests/cli/golden.sh): today lies beyond the model's span
samples s.csv
grep -v "^# acquired" s.csv > t.csv && rm s.csv
SOURCE_DATE_EPOCH=2000000000 fluxcal-cli fit t.csv --field igrf:1,1 --output cal.json
