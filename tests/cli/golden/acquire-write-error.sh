# golden case (tests/cli/golden.sh)
# A write error (here a file size limit; a full disk takes the same path)
# keeps every complete row that reached the disk, and says how many.
(ulimit -f 8; fluxcal-cli acquire --device sim:count=5000 --output s.csv --quiet); echo "exit $?"; grep -vc '^#' s.csv; tail -c 1 s.csv | od -c | head -1
