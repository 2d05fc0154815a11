# golden case (tests/cli/golden.sh)
# What the fit finds before fitting: a clipped axis (set aside, counted,
# warned about), one reading at 1e8 nT (set aside by the robust fit, not a
# refusal), readings in uT against a field in nT (refused, naming the unit
# that explains it; accepted once the unit is said).
fluxcal-cli acquire --device sim:seed=5,count=600 --output s.csv 2>/dev/null
awk -F, 'BEGIN{OFS=","} /^#/||/^t/{print;next} {if($4>35000)$4=35000; if($4<-35000)$4=-35000; print}' s.csv > clipped.csv
awk -F, 'BEGIN{OFS=","} !/^#/ && ++n==20{$2=1e8}1' s.csv > spike.csv
awk -F, 'BEGIN{OFS=","} /^#/||/^t/{print;next} {$2/=1000;$3/=1000;$4/=1000; print}' s.csv > ut.csv
fluxcal-cli fit clipped.csv --field 50000 | grep -E "saturated|error  "; fluxcal-cli fit spike.csv --field 50000 | grep -E "error  |outliers"; fluxcal-cli fit ut.csv --field 50000; echo "uT: $?"; fluxcal-cli fit ut.csv --field 50000 --unit uT | grep -E "error  "
