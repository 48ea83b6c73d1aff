source bench/device_run.sh none >/dev/null
compile_all
step cuda_options python3 bench/cuda_options.py --pops 200 2000 20000 --steps 30 --variants default prefetch0 prefetch1 prefetch2
ab_largest
step same_bits_20000 python3 bench/same_bits.py --baseline _baseline --pop 20000 --steps 20 --lanes 1
step same_bits_lanes python3 bench/same_bits.py --baseline _baseline --pop 400 --lanes 1 8 16
ROUNDS=1 ab
step cuda_options_2 python3 bench/cuda_options.py --pops 20000 --steps 30 --variants default prefetch0
