source bench/device_run.sh none >/dev/null
step cuda_options python3 bench/cuda_options.py --pops 20000 --steps 30 --variants default lanes2_reg200 lanes2_reg168
