#!/usr/bin/env bash
# This folder's device calls (after Warp is unpacked into /tmp/site as ../shared/gpu/README.md
# says), from the root with _baseline (b76bb7c) and _trees/_k*.py carried (the kernel files
# of loop_variants.py's trees in docs/results/h200-2026-12-25, which differ from HEAD's in
# that file alone: the trees are made on the device, in /tmp/trees):
#   bash docs/results/h200-2026-12-25b/run.sh first   # compile all; HEAD's bits and speed
#   bash docs/results/h200-2026-12-25b/run.sh small   # 200 and 2,000 snakes: every tree
#   bash docs/results/h200-2026-12-25b/run.sh rounds  # 20,000 snakes: every tree in turn, twice
#   bash docs/results/h200-2026-12-25b/run.sh combined  # _trees/_c.py: the bits, 2 rounds
#   bash docs/results/h200-2026-12-25b/run.sh more    # 3 rounds more of _c, HEAD, b76bb7c
source bench/device_run.sh none >/dev/null
trees() {  # 20,000 snakes (one thread a snake, 160 a block): HEAD, each _k tree, b76bb7c
  for t in . /tmp/trees/_k* _baseline; do
    (cd "$t" && export PYTHONPATH=/tmp/site:$PWD && step "${t##*/}_$1" \
      python3 bench/throughput.py --devices cuda:0 --pops 20000 --mujoco-max-pop 0)
  done
}
alternate() {  # alternate DIR...: 200, 2,000 and 20,000 snakes, each tree in turn (round $r)
  for d in "$@"; do
    (cd "$d" && export PYTHONPATH=/tmp/site:$d && step "${d##*/}_$r" \
      python3 bench/throughput.py --devices cuda:0 --pops 200 2000 20000 --mujoco-max-pop 0)
  done
}
case "$1" in
  first)
    for k in _trees/_k*.py; do
      t=/tmp/trees/$(basename "$k" .py)
      mkdir -p "$t" && cp -r snakewarp lpcsg cli bench grammars pyproject.toml "$t"/
      cp "$k" "$t/snakewarp/physics/_kernels.py"
    done
    load="import numpy as np; from snakewarp.physics import simulate; \
simulate(np.zeros((20000, 1, 14, 2), np.float32), device='cuda:0')"
    for t in /tmp/trees/_k*; do
      (cd "$t" && PYTHONPATH=/tmp/site:$PWD python3 -c "$load" >>"$OUT/log.txt" 2>&1) &
    done
    compile_all
    wait
    step same_bits python3 bench/same_bits.py --baseline _baseline --lanes 1 8 16
    ROUNDS=1 ab
    trees r1 ;;
  rounds) trees r2; trees r3 ;;
  small)  # 200 and 2,000 snakes (16 and 8 lanes a snake, the default launches): every tree
    load="import sys, numpy as np; from snakewarp.physics import simulate; \
simulate(np.zeros((int(sys.argv[1]), 1, 14, 2), np.float32), device='cuda:0')"
    for t in /tmp/trees/_k*; do
      for p in 200 2000; do
        (cd "$t" && PYTHONPATH=/tmp/site:$PWD python3 -c "$load" $p >>"$OUT/log.txt" 2>&1) &
      done
    done
    wait
    for t in . /tmp/trees/_k* _baseline; do
      (cd "$t" && export PYTHONPATH=/tmp/site:$PWD && step "${t##*/}_small" \
        python3 bench/throughput.py --devices cuda:0 --pops 200 2000 --mujoco-max-pop 0)
    done ;;
  combined)  # _c: every sweep loop but the back substitution's too (the kernel kept)
    R=$PWD t=/tmp/trees/_c
    mkdir -p $t && cp -r snakewarp lpcsg cli bench grammars pyproject.toml $t/
    cp _trees/_c.py $t/snakewarp/physics/_kernels.py
    load="import sys, numpy as np; from snakewarp.physics import simulate; \
p, l = map(int, sys.argv[1:]); \
simulate(np.zeros((p, 1, 14, 2), np.float32), device='cuda:0', lanes=l or None)"
    for v in "200 0" "2000 0" "20000 0" "2000 1" "400 8" "400 16"; do
      (cd $t && PYTHONPATH=/tmp/site:$t python3 -c "$load" $v >>"$OUT/log.txt" 2>&1) &
    done
    wait
    (cd $t && export PYTHONPATH=/tmp/site:$t
     step same_bits python3 bench/same_bits.py --baseline $R/_baseline --lanes 1 8 16
     step same_bits_g python3 bench/same_bits.py --baseline $R/_baseline --lanes 1 8 \
       --tables genotypes)
    for r in 1 2; do alternate $R/_baseline $t $R; done ;;
  more) for r in 3 4 5; do alternate /tmp/trees/_c $PWD $PWD/_baseline; done ;;
esac
