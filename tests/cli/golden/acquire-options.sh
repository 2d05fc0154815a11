# golden case (tests/cli/golden.sh)
fluxcal-cli acquire --device sim:seed=7,count=4,field=48000,noise=2,bias=100/-50/20,scale=1.01/0.99/1,nonorth_deg=0.1/0.2/0.3,ref=0.05,drift=30 --quiet
