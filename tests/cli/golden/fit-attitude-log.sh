# golden case (tests/cli/golden.sh): the magnetometer's readings and the aircraft's attitude
# in two files, the attitude log on a clock 500 s ahead and over part of the flight only:
# fit --attitude joins them by time (--attitude-offset), leaves out and counts the readings
# the log does not cover, and finds the mounting (2, -1.5, 3 deg); a log that does not
# overlap the readings is refused with both spans, and nothing is written
flight att.csv
awk -F, 'NR == 1 { print "t,bx,by,bz"; next } { print $1, $2, $3, $4 }' OFS=, att.csv > mag.csv
awk -F, 'NR == 1 { print "t,roll,pitch,yaw"; next } NR > 20 && NR < 280 { print $1 + 500, $5, $6, $7 }' OFS=, att.csv > ins.csv
fluxcal-cli fit mag.csv --attitude ins.csv --attitude-offset -500 --field-ned 17000,1200,46000 --output cal.json | sed -n '3,5p;$p'; fluxcal-cli apply --cal cal.json mag.csv --ned --attitude ins.csv | awk -F, '/^t,/ { print; next } /^#/ { next } $5 == "" { empty++; next } { n += ($5 - 17000) ^ 2 + ($6 - 1200) ^ 2 + ($7 - 46000) ^ 2; k++ } END { printf "NED error RMS %.2f nT over %d rows, %d rows without an attitude\n", sqrt(n / k), k, empty }'; fluxcal-cli fit mag.csv --attitude ins.csv --field-ned 17000,1200,46000 --output none.json
