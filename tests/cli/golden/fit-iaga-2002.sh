# golden case (tests/cli/golden.sh): IAGA-2002 observatory files, X Y Z and H D Z (D in
# minutes of arc), read as they come: header records kept as comments, t from DATE and
# TIME, a missing value (99999) leaves its row out, said; apply writes H and D back
samples s.csv seed=3,count=120
header() {
  for line in " Format                 IAGA-2002" " Source of Data         fluxcal tests" \
      " Station Name           Nowhere" " IAGA CODE              TST" " Geodetic Latitude      52.000" \
      " Geodetic Longitude     13.000" " Elevation              34" " Reported               $1" \
      " Sensor Orientation     $1" " Digital Sampling       0.1 second" \
      " Data Interval Type     instantaneous" " Data Type              variation"; do
    printf '%-69s|\n' "$line"
  done
  printf '%-69s|\n' "DATE       TIME         DOY     TST$(echo $1 | cut -c1)      TST$(echo $1 | cut -c2)      TST$(echo $1 | cut -c3)      TSTF"
}
rows() { awk -F, -v hdz="$1" '/^[0-9]/ { x = $2; y = $3; if (NR == 20) x = 99999;
  else if (hdz) { h = sqrt(x * x + y * y); y = atan2(y, x) * 10800 / 3.14159265358979; x = h }
  printf "2021-03-04 00:00:%06.3f 063 %11.3f %11.3f %11.3f %9.2f\n", $1, x, y, $4, 99999 }' s.csv; }
{ header XYZF; rows 0; } > xyz.min
{ header HDZF; rows 1; } > hdz.min
fluxcal-cli fit xyz.min --field igrf:52,13,0.034 --output xyz.json
fluxcal-cli fit hdz.min --field igrf:52,13,0.034 --json | grep -E '"(samples|date)"'; fluxcal-cli apply --cal xyz.json hdz.min | sed -n '14,17p'
