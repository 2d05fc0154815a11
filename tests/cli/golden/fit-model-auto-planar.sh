# golden case (tests/cli/golden.sh): a sensor turned about its z axis only (a vehicle on the ground)
{ echo 'bx,by,bz'; awk 'BEGIN{for(i=0;i<120;i++){p=i*0.05236;printf "%.3f,%.3f,%.3f\n",25000*1.002*cos(p)+53,25000*0.999*sin(p)+26,43301.27+81}}'; } > plane.csv
fluxcal-cli fit plane.csv --field 50000 --model auto --output cal.json
