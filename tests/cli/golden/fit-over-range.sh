# golden case (tests/cli/golden.sh)
# A sample file's over_range column (the USB protocol's flag, as acquire
# writes it): the readings it flags are set aside as saturated, whatever
# their values, and said.
fluxcal-cli acquire --device sim:seed=4,count=300 --output s.csv 2>/dev/null
awk -F, 'BEGIN{OFS=","} /^#/{print;next} /^t/{print $0",over_range";next} {n++; print $0","(n%50==7?1:0)}' s.csv > flagged.csv
fluxcal-cli fit flagged.csv --field 50000 | grep -E "samples|saturated"
