# golden case (tests/cli/golden.sh): what the simulated chamber made, fit takes apart
fluxcal-cli acquire --device sim:seed=2,count=600,temperature=10/40,bias_tempco=1/-0.6/0.8,scale_tempco=2e-5/-1e-5/3e-5 --output s.csv --quiet
fluxcal-cli fit s.csv --field 50000
