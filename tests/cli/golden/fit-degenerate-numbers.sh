# golden case (tests/cli/golden.sh)
# One huge reading with a subnormal component among fifty zero readings
# once hung the observability analysis; now both methods refuse.
{ echo bx,by,bz; echo 1e9,1e-310,1; for i in $(seq 50); do echo 0,0,0; done; } > s.csv
fluxcal-cli fit s.csv --field 50000; echo "batch: $?"; fluxcal-cli fit s.csv --field 50000 --method ekf
