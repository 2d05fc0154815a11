# golden case (tests/cli/golden.sh)
printf '# just a note\n# and another\n' > c.csv
fluxcal-cli fit c.csv --output cal.json
