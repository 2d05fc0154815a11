# golden case (tests/cli/golden.sh)
samples s.csv seed=4,count=60
fluxcal-cli fit s.csv --output rel.json >/dev/null 2>&1
fluxcal-cli export --cal rel.json --format matlab
