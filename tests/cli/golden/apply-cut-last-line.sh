# golden case (tests/cli/golden.sh): apply sets the cut last line aside too (it is not
# written uncorrected), on one thread and on two alike; --strict refuses
fluxcal-cli acquire --device sim:seed=3,count=60 --output full.csv --quiet
fluxcal-cli fit full.csv --field 50000 --output cal.json
head -c -9 full.csv > cut.csv
fluxcal-cli apply --cal cal.json cut.csv --threads 1 | tail -n 2; fluxcal-cli apply --cal cal.json cut.csv --threads 2 | tail -n 1; fluxcal-cli apply --cal cal.json cut.csv --strict --output never.csv
