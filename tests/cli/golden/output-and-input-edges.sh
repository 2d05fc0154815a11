# golden case (tests/cli/golden.sh)
# A full standard output is a failure that says so, help and version too; a
# folder is no input; a calibration read from a pipe keeps its first byte.
samples s.csv; calibration c.json; mkdir d
fluxcal-cli fit s.csv --field 50000 > /dev/full; echo "fit: $?"; fluxcal-cli --help > /dev/full; echo "help: $?"; fluxcal-cli --version > /dev/full; echo "version: $?"; fluxcal-cli fit d; echo "fit a folder: $?"; fluxcal-cli apply --cal d s.csv; echo "cal a folder: $?"; cat c.json | fluxcal-cli apply --cal /dev/stdin s.csv --output o.csv; echo "cal from a pipe: $?"
