# golden case (tests/cli/golden.sh)
fluxcal-cli apply --help
