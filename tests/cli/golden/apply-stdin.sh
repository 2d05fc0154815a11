# golden case (tests/cli/golden.sh)
samples s.csv seed=2,count=3
calibration cal.json
fluxcal-cli apply --cal cal.json - < s.csv
