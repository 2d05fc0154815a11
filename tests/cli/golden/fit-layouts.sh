# golden case (tests/cli/golden.sh): the layouts other tools write, read as they come:
# phyphox (units in the names), a spreadsheet's decimal commas, ISO 8601 times (the
# acquisition date for IGRF), Sensor Logger, PX4's sensor_mag from ulog2csv
samples s.csv seed=3,count=60
awk -F, '/^[0-9]/ {printf "%s,%.9g,%.9g,%.9g\n", $1, $2/1000, $3/1000, $4/1000}' s.csv > uT.rows
awk -F, '/^[0-9]/ {printf "%s,%.9g,%.9g,%.9g\n", $1*1e6, $2/1e5, $3/1e5, $4/1e5}' s.csv > G.rows
{ echo '"Time (s)","Magnetic Field x (µT)","Magnetic Field y (µT)","Magnetic Field z (µT)","Absolute field (µT)"'; awk -F, '{print $0 ",50"}' uT.rows; } > phyphox.csv
{ echo 't;bx;by;bz'; awk -F, '/^[0-9]/ {print $1 ";" $2 ";" $3 ";" $4}' s.csv | tr . ,; } > sheet.csv
{ echo 'time,Bx [nT],By [nT],Bz [nT]'; awk -F, '/^[0-9]/ {printf "2019-05-03T12:00:%06.3f,%s,%s,%s\n", $1, $2, $3, $4}' s.csv; } > iso.csv
{ echo 'time,seconds_elapsed,z,y,x'; awk -F, '{printf "%d,%s,%s,%s,%s\n", 1.7e18 + $1 * 1e9, $1, $4, $3, $2}' uT.rows; } > logger.csv
{ echo 'timestamp,timestamp_sample,device_id,x,y,z,error_count'; awk -F, '{printf "%d,%d,396809,%s,%s,%s,0\n", $1 + 1e6, $1 + 1e6 - 90, $2, $3, $4}' G.rows; } > px4.csv
for f in phyphox sheet logger px4; do fluxcal-cli fit $f.csv --field 50000 --json | grep -E '"(samples|unit)"'; done; fluxcal-cli fit iso.csv --field igrf:52.5,13.4,0 --json | grep -E '"date'
