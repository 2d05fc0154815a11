# golden case (tests/cli/golden.sh): --columns is taken over the header's names, but
# not silently when the header names bx, by or bz in another column
samples s.csv seed=6,count=60
fluxcal-cli fit s.csv --columns tyxz --field 50000 --json | grep '"samples"'
