# golden case (tests/cli/golden.sh): a third magnetometer (bx3, by3, bz3; here the second's
# readings turned by 90 deg about z, with offsets and scale factors of their own): fit
# --sensor 3 --against the first's calibration turns it into the first's frame, and apply
# --sensor 3 corrects its columns alone
fluxcal-cli acquire --device sim:vehicle=tumble,second=1,second_mount=0/180/90,count=2000,seed=2 --output v.csv
awk -F, '/^#/ { next } /^t,/ { print "t,bx,by,bz,bx2,by2,bz2,bx3,by3,bz3"; next } { printf "%s,%s,%s,%s,%s,%s,%s,%.4f,%.4f,%.4f\n", $1, $2, $3, $4, $15, $16, $17, -1.001 * $16 + 30, 0.999 * $15 - 12, 1.0005 * $17 + 7 }' v.csv > three.csv
fluxcal-cli fit three.csv --field 50000 --output first.json | sed -n '3p'; fluxcal-cli fit three.csv --sensor 3 --against first.json --output third.json | sed -n '3,5p'; fluxcal-cli apply --cal third.json three.csv --sensor 3 | sed -n '/^t,/,+1p'
