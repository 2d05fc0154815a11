# golden case (tests/cli/golden.sh)
fluxcal-cli acquire --device usb-thing:1234
