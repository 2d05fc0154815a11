# golden case (tests/cli/golden.sh)
# A set large enough for the fit's AVX kernels, where the processor has AVX,
# with spikes and a disturbed stretch: every build (CI builds one without
# those kernels, -DFLUXCAL_PORTABLE=ON) must write these same bytes.
fluxcal-cli acquire --quiet --device sim:seed=5 --count 6000 --output raw.csv
awk -F, 'BEGIN { OFS = "," } /^#/ || $2 == "bx" { print; next } { n++; if (n % 97 == 0) $2 += 9000; if (n > 3000 && n <= 3040) $3 += 250; print }' raw.csv > s.csv
fluxcal-cli fit s.csv --field 50000 --json
