source bench/device_run.sh none >/dev/null
compile_all
step same_bits_genotypes python3 bench/same_bits.py --baseline _baseline --tables genotypes --lanes 1 8 16
step same_bits_20000 python3 bench/same_bits.py --baseline _baseline --pop 20000 --steps 20 --lanes 1
step lanes python3 bench/lanes.py --pops 200 1056 --lanes 1 4 8 16
step robustness python3 bench/robustness.py --device cuda:0
step cpu_vs_cuda python3 bench/cpu_vs_cuda.py --device cuda:0 --population 2000
SHAPES="2000 20 8,2000 20 16,20000 10" stalls
