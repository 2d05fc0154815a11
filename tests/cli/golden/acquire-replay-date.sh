# golden case (tests/cli/golden.sh): a replay keeps the recording's acquisition date
# (the field model's date comes from it) and says when it was replayed
printf '# acquired: 2015-06-01T08:30:00Z\nt,bx,by,bz\n0,1,2,3\n0.1,4,5,6\n' > old.csv
fluxcal-cli acquire --device file:old.csv --output -
