# golden case (tests/cli/golden.sh)
# Names with a newline stay inside their comment line (no header is
# injected), and SOURCE_DATE_EPOCH must be a time from 1970 to 9999.
samples "$(printf 's\nbx,by,bz.csv')"
SOURCE_DATE_EPOCH=1700000000 fluxcal-cli acquire --device "$(printf 'file:s\nbx,by,bz.csv')" --output o.csv --quiet; echo "newline: $?"; grep -c '^bx\|^t,' o.csv; grep 'device:' o.csv; SOURCE_DATE_EPOCH=99999999999999 fluxcal-cli acquire --device sim:count=3 --output p.csv; echo "epoch: $?"; rm "$(printf 's\nbx,by,bz.csv')"
