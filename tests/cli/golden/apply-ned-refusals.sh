# golden case (tests/cli/golden.sh): apply --ned needs an attitude-aided calibration and
# readings that carry their attitude; refused before anything is written otherwise
samples s.csv seed=3,count=60
fluxcal-cli fit s.csv --field 50000 --output cal.json
fluxcal-cli apply --cal cal.json s.csv --ned --output never.csv
