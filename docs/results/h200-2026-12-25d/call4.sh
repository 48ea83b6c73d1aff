source bench/device_run.sh none >/dev/null
compile_all
ROUNDS=3 ab
ab_largest
step same_bits python3 bench/same_bits.py --baseline _baseline --lanes 1 8 16
