# golden case (tests/cli/golden.sh)
samples s.csv seed=5,count=120
{ echo "Time;Mag_X;Mag_Y;Mag_Z"; grep -v "^#" s.csv | tail -n +2 | awk -F, '{printf "%s;%.6f;%.6f;%.6f\n", $1, $2/1000, $3/1000, $4/1000}'; } > phone.csv
fluxcal-cli fit phone.csv --unit uT --field 50000 --output cal.json
