# golden case (tests/cli/golden.sh): the simulator's aircraft with two magnetometers (the
# second at roll 180, yaw -90 deg from the body, its own errors); acquire writes bx2, by2,
# bz2; the first is fitted against the attitude (its mounting), the second against the
# first's calibration, which corrects into the body frame: the second's rotation is its
# own mounting, and the two agree after it; a third magnetometer the file lacks is named
fluxcal-cli acquire --device sim:vehicle=aircraft,mount=2/-1.5/3,second=1,second_mount=180/0/-90,count=3000,seed=4 --output v.csv; sed -n '/^t,/p' v.csv; fluxcal-cli fit v.csv --field-ned 25000,0,43301.2701892219 --output first.json | sed -n '4p'; fluxcal-cli fit v.csv --sensor 2 --against first.json --output second.json | sed -n '3,5p'; fluxcal-cli fit v.csv --sensor 3 --against first.json
