# golden case (tests/cli/golden.sh): the simulator's tumble with its gyro (gx, gy, gz,
# rad/s) and no field model: fit --gyro finds the nine, the sensor's rotation from the
# gyro's frame (the mounting, 1.5, -1, 2.5 deg) and the gyro's bias from the field's
# turn against the rates; --gyro on a file without the rates is refused, nothing written
flight att.csv
fluxcal-cli acquire --device sim:vehicle=tumble,mount=1.5/-1/2.5,count=1500,seed=3 --output v.csv; sed -n '/^t,/p' v.csv; awk -F, '/^[0-9]/ { $12 += 0.01; $13 -= 0.005 } { print }' OFS=, v.csv > biased.csv; fluxcal-cli fit biased.csv --field 50000 --gyro --output cal.json | sed -n '2,5p'; fluxcal-cli fit att.csv --gyro --output none.json
