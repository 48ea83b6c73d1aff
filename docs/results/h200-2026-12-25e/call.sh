source bench/device_run.sh none >/dev/null
compile_all
step cuda_options_full python3 bench/cuda_options.py --pops 20000 --steps 180 --variants default prefetch0 prefetch1u
ab_largest
step cuda_options_30 python3 bench/cuda_options.py --pops 200 2000 20000 --steps 30 --variants default prefetch1u
ab_largest
ROUNDS=1 ab
step same_bits_20000 python3 bench/same_bits.py --baseline _baseline --pop 20000 --steps 20 --lanes 1
