# golden case (tests/cli/golden.sh): IGRF on a replayed recording is taken at the
# recording's date (2015), not the replay's
fluxcal-cli acquire --device sim:seed=3,count=200 --output s.csv --quiet
sed 's/^# acquired: .*/# acquired: 2015-06-01T08:30:00Z/' s.csv > old.csv
fluxcal-cli acquire --device file:old.csv --output replayed.csv --quiet
fluxcal-cli fit replayed.csv --field igrf:52.5,13.4,0.03
