#!/bin/bash
# the twenty-eighth session's second device call (run from the repository root; _baseline/ = git archive 1d87594)
source bench/device_run.sh none
step same_bits python3 bench/same_bits.py --baseline _baseline --lanes 1 4 8 16
step lanes python3 bench/lanes.py --pops 200 1056 --lanes 1 4 8 16
ab_largest
step ab_head_2000 python3 bench/throughput.py --devices cuda:0 --pops 2000 --mujoco-max-pop 0
(cd _baseline && export PYTHONPATH=/tmp/site:$PWD && step ab_base_2000 python3 bench/throughput.py --devices cuda:0 --pops 2000 --mujoco-max-pop 0)
step robustness python3 bench/robustness.py --device cuda:0
step cuda_options python3 bench/cuda_options.py --pops 2000 20000 --steps 30 --variants computed
