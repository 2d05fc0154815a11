# golden case (tests/cli/golden.sh): a cycle needs a run of known length
fluxcal-cli acquire --device sim:count=0,temperature=10/40
