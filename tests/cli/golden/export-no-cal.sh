# golden case (tests/cli/golden.sh)
fluxcal-cli export --format px4
