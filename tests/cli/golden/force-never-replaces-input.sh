# golden case (tests/cli/golden.sh)
# --force replaces outputs, never an input: not standard input, not the
# file a file: device replays, not an output named twice another way.
samples s.csv
fluxcal-cli fit - --field 50000 --output s.csv --force < s.csv; echo "fit from stdin: $?"; fluxcal-cli acquire --device file:s.csv --output ./s.csv --force --quiet; echo "acquire from file: $?"; fluxcal-cli fit s.csv --field 50000 --output r.json --report ./r.json --force; echo "fit twice one name: $?"
