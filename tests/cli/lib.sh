# SPDX-License-Identifier: GPL-3.0-or-later
# Helpers for golden cases: every input is made here, from text, by the case.

# samples FILE [SIM-OPTIONS]: a simulated sample file.
samples() {
  fluxcal-cli acquire --quiet --device "sim:${2:-seed=7}" --output "$1"
}

# calibration FILE: a calibration fitted to simulated samples.
calibration() {
  samples .cal-input.csv seed=11
  fluxcal-cli fit .cal-input.csv --field 50000 --output "$1" >/dev/null
  rm -f .cal-input.csv
}

# rows N: N sample rows around a sphere of 50000 nT (a golden-angle spiral).
rows() {
  awk -v n="$1" 'BEGIN {
    for (i = 0; i < n; i++) {
      z = 1 - (2 * i + 1) / n; r = sqrt(1 - z * z); p = i * 2.399963229728653;
      printf "%.3f,%.3f,%.3f\n", 50000 * r * cos(p) + 50, 50000 * r * sin(p) - 20, 50000 * z + 80
    }
  }'
}

# split_reference SAMPLES FLUXGATE LOG [EVERY] [SHIFT]: a simulated file with
# a ref column as a fluxgate file (t,bx,by,bz) and a separate log (t,ref) of
# every EVERY-th row (default 10) whose clock reads SHIFT s ahead (default 0).
split_reference() {
  awk -F, '/^#/ {next} $1 == "t" {print "t,bx,by,bz"; next} {print $1 "," $2 "," $3 "," $4}' \
    "$1" > "$2"
  awk -F, -v every="${4:-10}" -v shift="${5:-0}" '/^#/ {next} $1 == "t" {print "t,ref"; next}
    {if (n++ % every == 0) printf "%.10g,%s\n", $1 + shift, $5}' "$1" > "$3"
}
