# one call, most important first: HEAD on the GPU (check), speed against e0daf9d (precise both),
# the fast_math bisection, Fig. 5 at HEAD
set -u
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"
bash bench/device_run.sh verify > /dev/null 2>&1
grep -v "^|" "$OUT/log.txt" | grep -v "^$" | head -60; grep "^| seed 0\|^| seed 13" "$OUT/log.txt"
B="python3 bench/throughput.py --devices cuda:0 --mujoco-max-pop 0 --precise"
(cd _baseline && PYTHONPATH=/tmp/site:$PWD $B --pops 200 2000 2>&1 | grep "^cuda" | sed "s/^/base /")
$B --pops 200 2000 2>&1 | grep "^cuda" | sed "s/^/head /"
$B --pops 200 2000 --fast-math 2>&1 | grep "^cuda" | sed "s/^/head fast /"
(cd _baseline && PYTHONPATH=/tmp/site:$PWD $B --pops 20000 2>&1 | grep "^cuda" | sed "s/^/base /")
$B --pops 20000 2>&1 | grep "^cuda" | sed "s/^/head /"
cd _fm
for v in 0 15 16 32; do
  SNAKEWARP_FM=$v timeout 100 python3 fm_eval.py fast$v cuda:0 fast 2>&1 | grep -v warning | tail -2
done
SNAKEWARP_FM=0 FM_HOLD=0 python3 fm_eval.py fast_nohold cuda:0 fast 2>&1 | grep -v warning | tail -2
cd ..
python3 bench/experiment.py --device cuda:0 --runs 10 --no-baseline --out /tmp/f5 2>&1 | tail -14
tar -C /tmp -cJf "$OUT/f5.tar.xz" --exclude=checkpoint.json f5
cd _fm
for v in 1 2 4 8; do
  SNAKEWARP_FM=$v timeout 100 python3 fm_eval.py fast$v cuda:0 fast 2>&1 | grep -v warning | tail -2
done
