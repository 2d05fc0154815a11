# golden case (tests/cli/golden.sh)
# apply judges the readings against the calibration: readings a thousand
# times smaller than those it was fitted on are a warning, or with --strict
# a refusal that writes nothing; its own output is refused as input unless
# --reapply says it is meant.
fluxcal-cli acquire --device sim:seed=5,count=200 --output s.csv 2>/dev/null
fluxcal-cli fit s.csv --field 50000 --output cal.json >/dev/null
awk -F, 'BEGIN{OFS=","} /^#/||/^t/{print;next} {$2/=1000;$3/=1000;$4/=1000; print}' s.csv > ut.csv
fluxcal-cli apply --cal cal.json s.csv --output once.csv
fluxcal-cli apply --cal cal.json ut.csv --output a.csv; echo "warned: $?"; fluxcal-cli apply --cal cal.json ut.csv --output b.csv --strict; echo "strict: $?"; fluxcal-cli apply --cal cal.json once.csv --output c.csv; echo "again: $?"; fluxcal-cli apply --cal cal.json once.csv --output d.csv --reapply; echo "reapply: $?"
