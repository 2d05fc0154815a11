# golden case (tests/cli/golden.sh)
# A turn about x wobbling 20 degrees with a 3 uT x offset: planar-x, which
# holds bx at 0, is refused, naming the model that puts it at 3000 nT;
# auto fits that model and shows the comparison. Ten readings are too few,
# and the refusal says so rather than suggest the model it refused.
awk 'BEGIN { print "bx,by,bz"; pi = atan2(0, -1);
  for (k = 0; k < 600; k++) { psi = 4 * pi * k / 599; t = 20 * pi / 180 * sin(7 * psi);
    x = 30000; y = 40000 * cos(psi); z = 40000 * sin(psi);
    printf "%.3f,%.3f,%.3f\n", cos(t) * x + sin(t) * z + 3000 + 0.5 * sin(13 * k), y + 0.5 * cos(7 * k), -sin(t) * x + cos(t) * z + 0.5 * sin(5 * k) } }' > band.csv
head -11 band.csv > ten.csv
fluxcal-cli fit band.csv --field 50000 --model planar-x; echo "planar-x: $?"; fluxcal-cli fit band.csv --field 50000 --model auto | grep -E "^  model|models compared|^   +[a-z-]+ +[0-9] parameters"; fluxcal-cli fit ten.csv --field 50000; echo "ten: $?"
