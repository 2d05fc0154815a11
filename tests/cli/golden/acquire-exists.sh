# golden case (tests/cli/golden.sh)
echo precious > s.csv
fluxcal-cli acquire --device sim --output s.csv
