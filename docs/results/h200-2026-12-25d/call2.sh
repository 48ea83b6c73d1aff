# scratch: offsets32 on the device (session 35); run from the repository root
source bench/device_run.sh none >/dev/null
load="import sys, numpy as np; from snakewarp.physics import simulate; \
d, p, l, *audit = sys.argv[1:]; a = np.zeros((int(p), 1, 14, 2), np.float32); \
simulate(a, device=d, lanes=int(l) or None)"
root=$PWD
for v in "cuda:0 2000 1" "cuda:0 20000 0"; do
  (cd _k1 && PYTHONPATH=/tmp/site:$PWD python3 -c "$load" $v >>"$OUT/log.txt" 2>&1) &
done
compile_all
wait
step same_bits python3 bench/same_bits.py --baseline _baseline --lanes 1 4 8 16
step same_bits_400 python3 bench/same_bits.py --baseline _baseline --pop 400 --lanes 1 2 4
(cd _k1 && export PYTHONPATH=/tmp/site:$PWD && step k1_same_bits python3 bench/same_bits.py --baseline ../_baseline --lanes 1)
ROUNDS=3 ab
ab_largest
(cd _k1 && export PYTHONPATH=/tmp/site:$PWD && step k1_20000 python3 bench/throughput.py --devices cuda:0 --pops 20000 --mujoco-max-pop 0)
step lanes_2000 python3 bench/lanes.py --pops 2000 --lanes 8 16
