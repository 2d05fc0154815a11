# golden case (tests/cli/golden.sh): the reference log is an input: --output or --report
# onto it, by its name, ./name, a symlink, a hard link or as standard input, --force or
# not, is refused and the log is kept byte for byte
samples r.csv seed=4,count=200,ref=0.1
split_reference r.csv fg.csv log.csv
cp log.csv log.orig; ln -s log.csv link.csv; ln log.csv hard.csv
fluxcal-cli fit fg.csv --reference log.csv --output log.csv --force; fluxcal-cli fit fg.csv --reference log.csv --output c.json --report ./log.csv --force; fluxcal-cli fit fg.csv --reference log.csv --output link.csv --force; fluxcal-cli fit fg.csv --reference log.csv --output hard.csv --force; fluxcal-cli fit fg.csv --reference - --output log.csv --force < log.csv; cmp log.csv log.orig && echo "log kept"
