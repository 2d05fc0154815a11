# golden case (tests/cli/golden.sh): two magnetometers recorded in two files on their own
# clocks and rates (the simulator's tumble, a seed moving it alike at any rate): the second
# at 10 Hz, the first at 25 Hz on a clock 50 s ahead and for 160 s of the 200; fit
# --against --against-readings joins them by time, leaves out and counts the readings the
# first's file does not cover, and turns the second into the first's frame (90 deg about z)
fluxcal-cli acquire --device sim:vehicle=tumble,second=1,second_mount=0/0/90,count=2000,seed=21 --output both.csv
fluxcal-cli acquire --device sim:vehicle=tumble,rate=25,count=4000,seed=21 --output fast.csv
awk -F, '/^#/ { next } /^t,/ { print "t,bx,by,bz"; next } { print $1, $15, $16, $17 }' OFS=, both.csv > second.csv
awk -F, '/^#/ { next } /^t,/ { print "t,bx,by,bz"; next } { print $1 + 50, $2, $3, $4 }' OFS=, fast.csv > first.csv
fluxcal-cli fit first.csv --field 50000 --output first.json | sed -n '3p'; fluxcal-cli fit second.csv --against first.json --against-readings first.csv --against-offset -50 --output second.json | sed -n '3,6p;$p'
