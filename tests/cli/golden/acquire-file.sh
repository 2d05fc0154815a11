# golden case (tests/cli/golden.sh)
fluxcal-cli acquire --device sim:seed=3,count=12 --output s.csv
