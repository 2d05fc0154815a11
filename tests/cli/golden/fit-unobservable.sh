# golden case (tests/cli/golden.sh)
{ echo 'bx,by,bz'; awk 'BEGIN{for(i=0;i<60;i++){p=i*0.1047;printf "%.3f,%.3f,81\n",50000*cos(p)+53,50000*sin(p)+26}}'; } > plane.csv
fluxcal-cli fit plane.csv --field 50000 --output cal.json
