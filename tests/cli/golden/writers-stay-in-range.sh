# golden case (tests/cli/golden.sh)
# The writers never write what the reader refuses: a simulated field beyond
# 1e9 nT (left out and said), timestamps that overflow, a correction that does.
samples s.csv; calibration c.json; awk 'edit { sub(/[-+0-9.eE]+/, "1e-305"); edit = 0 } /"scale": \[/ { edit = 1 } { print }' c.json > tiny.json
fluxcal-cli acquire --device sim:count=5,field=2e9 --output f.csv; echo "field: $?"; fluxcal-cli acquire --device sim:count=5,rate=1e-320 --output r.csv --quiet; echo "rate: $?"; grep -vc '^#' r.csv; fluxcal-cli apply --cal tiny.json s.csv --output t.csv; echo "apply: $?"
