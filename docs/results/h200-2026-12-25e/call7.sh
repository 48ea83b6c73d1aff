source bench/device_run.sh none >/dev/null
compile_all
step cuda_options python3 bench/cuda_options.py --pops 200 2000 20000 --steps 30 --variants default carry
ROUNDS=2 ab
ab_largest
step cuda_options_full python3 bench/cuda_options.py --pops 200 2000 --steps 180 --variants default carry
step same_bits python3 bench/same_bits.py --baseline _baseline --pop 400 --lanes 1 8 16
