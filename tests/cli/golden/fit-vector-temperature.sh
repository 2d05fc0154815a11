# golden case (tests/cli/golden.sh): a temperature column beside a vector reference is
# not dropped without a word: the vector calibration has no temperature terms
coil c.csv
awk -F, '/^#/ {print; next} !h {print $0 ",temp"; h = 1; next} {print $0 "," 20 + NR / 50}' c.csv > ct.csv
fluxcal-cli fit ct.csv --json | grep -A1 '"warnings"'
