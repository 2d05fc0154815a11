#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# What fit writes, instrument software reads: for a calibration of each kind
# (sensor, thermal, vector), fluxcal-cli fits a sample file and applies the
# calibration; then examples/instrument.c and its C++ twin, given the file
# back as a device (file:) and the calibration fit wrote, must print apply's
# corrected field to 1e-12 of each reading's modulus. The thermal run is
# played once more live from the simulator, which makes the same readings.
#   check_consumers.sh FLUXCAL_CLI INSTRUMENT INSTRUMENT_CPP WORK_DIR
set -eu
cli=$1 c_program=$2 cpp_program=$3 work=$4
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$work"
mkdir -p "$work"
cd "$work"
. "$here/../cli/lib.sh"

chamber=sim:seed=2,count=600,temperature=10/40,bias_tempco=1/-0.6/0.8,scale_tempco=2e-5/-1e-5/3e-5
"$cli" acquire --quiet --device sim:seed=11,count=300 --output sensor.csv
"$cli" acquire --quiet --device "$chamber" --output thermal.csv
coil vector.csv 120

# same FILE_A FILE_B: the bx,by,bz columns of two CSV files agree to 1e-12
# of each reading's modulus; the largest difference is printed
same() {
  awk -F, '
    FNR == 1 { file++ }
    /^#/ { next }
    !($0 ~ /^[-0-9]/) { for (i = 1; i <= NF; i++) col[file, $i] = i; next }
    {
      x = $col[file, "bx"]; y = $col[file, "by"]; z = $col[file, "bz"]
      if (file == 1) { k = ++rows1; ax[k] = x; ay[k] = y; az[k] = z }
      else {
        k = ++rows2
        m = sqrt(x * x + y * y + z * z)
        d = sqrt((x - ax[k]) ^ 2 + (y - ay[k]) ^ 2 + (z - az[k]) ^ 2) / m
        if (d > worst) worst = d
      }
    }
    END {
      if (rows1 != rows2 || rows1 == 0) { printf "%d rows against %d\n", rows1, rows2; exit 1 }
      printf "%d readings, largest difference %.3g of the modulus\n", rows1, worst
      exit worst > 1e-12
    }' "$1" "$2"
}

for kind in sensor thermal vector; do
  field="--field 50000"
  [ $kind = vector ] && field=
  # shellcheck disable=SC2086
  "$cli" fit $kind.csv $field --output cal-$kind.json > /dev/null
  # the file says its kind by the sections it has (docs/formats.md)
  case $kind in
    sensor) ! grep -q '"temperature"\|"rotation"' cal-$kind.json ;;
    thermal) grep -q '"temperature"' cal-$kind.json ;;
    vector) grep -q '"rotation"' cal-$kind.json ;;
  esac || { echo "check_consumers: cal-$kind.json is not of kind $kind" >&2; exit 1; }
  "$cli" apply $kind.csv --cal cal-$kind.json --output applied-$kind.csv
  for program in "$c_program" "$cpp_program"; do
    "$program" "file:$kind.csv" cal-$kind.json > out.csv 2> err.txt
    printf '%s, %s: ' "$(basename "$program")" $kind
    same applied-$kind.csv out.csv || { echo "check_consumers: $program differs from apply" >&2; cat err.txt >&2; exit 1; }
  done
done
for program in "$c_program" "$cpp_program"; do
  "$program" "$chamber" cal-thermal.json > live.csv
  printf '%s, thermal, live: ' "$(basename "$program")"
  same applied-thermal.csv live.csv
  # a calibration with temperature terms and a device without temperature
  if "$program" sim:count=5 cal-thermal.json > /dev/null 2> err.txt; then
    echo "check_consumers: $program corrected without temperatures" >&2; exit 1
  fi
  grep -q "has temperature terms" err.txt
done
echo "check_consumers: every kind, C and C++, as apply gives it"
