# golden case (tests/cli/golden.sh): a replay of a recording that does not say when it
# was taken says nothing of it either, rather than giving the replay's date
printf 't,bx,by,bz\n0,1,2,3\n0.1,4,5,6\n' > old.csv
fluxcal-cli acquire --device file:old.csv --output -
