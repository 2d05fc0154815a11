# golden case (tests/cli/golden.sh)
fluxcal-cli acquire --device sim:temperature=warm --count 3
