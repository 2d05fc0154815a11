# golden case (tests/cli/golden.sh): a chamber cycle, the temperature in its own column
fluxcal-cli acquire --device sim:seed=7,count=5,temperature=10/40,bias_tempco=1/-0.6/0.8,scale_tempco=2e-5/-1e-5/3e-5 --quiet
