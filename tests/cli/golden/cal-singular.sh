# golden case (tests/cli/golden.sh)
samples s.csv
calibration cal.json
python3 -c "import json;d=json.load(open('cal.json'));d['scale'][1]=0;json.dump(d,open('cal.json','w'))"
fluxcal-cli apply --cal cal.json s.csv --output c.csv
