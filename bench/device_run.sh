#!/usr/bin/env bash
# The GPU benchmarks as run on the lent device (see ../shared/gpu/README.md for bringing Warp).
# Usage on the device, after Warp and the wheels are unpacked into /tmp/site:
#   bash bench/device_run.sh all     # speed, then scale, most important first (one call)
#   bash bench/device_run.sh speed   # CUDA smoke, a full evolution on GPU + host cores and on
#                                    # the GPU alone, the Fig. 5 experiment on GPU + host cores
#                                    # (kept as experiment.tar.xz), throughput beside MuJoCo Warp,
#                                    # what the sweep cap costs a launch
#   bash bench/device_run.sh scale   # the largest population, CPU/CUDA agreement, evolution
#                                    # and Fig. 5 on the GPU alone, compile options
#   bash bench/device_run.sh lanes   # threads per snake: speed and bit-identity (race check)
#   bash bench/device_run.sh fig5    # Fig. 5 on the fast_math build (the default), then the
#                                    # precise one (issue #5's open target; ~4 min)
#   bash bench/device_run.sh targets # throughput precise and fast_math (beside the tree in
#                                    # _baseline/, if there is one), phases and the warps'
#                                    # waiting, robustness and CPU agreement, lanes of both
#                                    # builds (issue #3's open targets; ~6 min)
#   bash bench/device_run.sh ab      # throughput of this tree and of the one in _baseline/ in
#                                    # turn, ROUNDS (3) rounds at 200 and 2,000, one at 20,000
#   bash bench/device_run.sh check   # the same bits as the tree in _baseline/ (if there is
#                                    # one), the audited robustness tables, CPU/CUDA agreement,
#                                    # lanes' bit-identity, throughput beside MuJoCo Warp at 2,000
#   bash bench/device_run.sh ab+check  # both, most important first (~7 min)
#   bash bench/device_run.sh quick     # ab+check without MuJoCo Warp (no .wpdev/4 to carry)
#   bash bench/device_run.sh brief     # check, then one round of ab at 200 and 2,000 (~4 min)
#   bash bench/device_run.sh verify    # check alone (the audited tables, agreement, lanes)
#   bash bench/device_run.sh agreement # CPU/CUDA agreement per distinct table, the precise build
#                                      # and the fast_math one (~3 min; SnakeConfig.fast_math)
#   bash bench/device_run.sh gp        # what GP's populations cost: Fig. 5 on the default build,
#                                      # throughput on random genotypes' tables (~3 min)
#   bash bench/device_run.sh record    # gp, then throughput on the default tables, then check
#                                      # without compiling first (~5 min; a session's record)
#   bash bench/device_run.sh stalls    # Nsight Compute's warp states per machine instruction at
#                                      # 200, 2,000 (8 and 4 lanes) and 20,000 snakes, as
#                                      # stalls.tar.xz for bench/stalls.py summarize (~5 min;
#                                      # SHAPES="pop steps [lanes],..." for others)
#   bash bench/device_run.sh options   # CUDA builds (masked blocks stored or computed in every
#                                      # shape, register caps, shared spills, 2 lanes, prefetches)
#                                      # at 200, 2,000, 20,000 snakes: time, same results
# (bench/block_dim.py, the launch-shape sweep, ran in an earlier call: docs/results/h200-*)
# Every step's output is appended to $OUT/log.txt (few files travel back from the device); a
# failing step does not stop the others.
set -u
export PYTHONPATH=/tmp/site:$PWD${PYTHONPATH:+:$PYTHONPATH}
OUT=${OUT:-/tmp/out}
mkdir -p "$OUT"
step() {  # step NAME COMMAND...: run, log, time
  local name=$1; shift
  local t0=$SECONDS
  echo "== $name: $*" >>"$OUT/log.txt"
  "$@" >>"$OUT/log.txt" 2>&1
  echo "== $name: rc=$? in $((SECONDS - t0)) s" >>"$OUT/log.txt"
}
git rev-parse HEAD >"$OUT/commit.txt" 2>/dev/null || true
# the kernel's own hash (what runs' meta.json record): the device copy's git HEAD can be stale
python3 -c "from snakewarp.physics import physics_fingerprint; print(physics_fingerprint())" \
  >"$OUT/physics.txt" 2>/dev/null || true
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader >"$OUT/gpu.txt"
cat "$OUT/gpu.txt"
speed() {  # most important first: a call may be taken back before its end
  step smoke python3 -c "import numpy as np; from snakewarp.physics import simulate; \
from snakewarp.gaits import sidewinding; from snakewarp.snake import SnakeConfig; s=SnakeConfig(); \
a=np.stack([sidewinding(s)]*4); c=simulate(a, s, device='cuda:0').com; g=simulate(a, s).com; \
print('cuda', c[:, -1], 'cpu', g[:, -1]); a=np.concatenate([a[:, :20]] * 100); \
h=simulate(a, s, device='cuda:0+cpu').com; c=simulate(a, s, device='cuda:0').com; \
g=simulate(a, s).com; print('hybrid of 400 = cuda on the first 190:', \
np.array_equal(h[:190], c[:190]), '= cpu on the last 210:', np.array_equal(h[190:], g[190:]))"
  step evolve_hybrid python3 bench/evolve.py --device cuda:0+cpu --baseline-trials 4 \
    --out /tmp/ev_hybrid
  cp /tmp/ev_hybrid/stats.jsonl "$OUT/evolve_stats.jsonl"
  step experiment python3 bench/experiment.py --device cuda:0+cpu --runs 10 --out /tmp/fig5-any
  tar -C /tmp -cJf "$OUT/experiment.tar.xz" --exclude=checkpoint.json fig5-any
  step throughput python3 bench/throughput.py --devices cuda:0 cuda:0+cpu --pops 200 2000 20000 \
    --mujoco-max-pop 200
  step servo_torque python3 bench/servo_torque.py --device cuda:0 --sweeps 3 6 12
}
scale() {  # most important first: the largest population, agreement, the GPU-alone runs
  step population python3 -c "import sys; sys.path.insert(0, 'tests/hardening'); \
import hardkit; [print(r, flush=True) for r in hardkit.population_search('cuda:0', steps=2, start=65536)]"
  step cpu_vs_cuda python3 bench/cpu_vs_cuda.py --device cuda:0 --population 2000
  step throughput_hybrid python3 bench/throughput.py --devices cuda:0+cpu cuda:0 --pops 200 20000
  step evolve_gpu python3 bench/evolve.py --device cuda:0 --baseline-trials 0 --out /tmp/ev_gpu
  step experiment_gpu python3 bench/experiment.py --device cuda:0 --runs 10
  step cuda_options python3 bench/cuda_options.py --pops 200 4000 --steps 30 --variants precise
}
lanes() {  # threads per snake, then what the default launch gives for a generation and Fig. 5
  step lanes python3 bench/lanes.py --pops 200 528 1056 4000 --lanes 1 8 16 32
  step throughput python3 bench/throughput.py --devices cuda:0 cuda:0+cpu --pops 200 2000 20000 \
    --mujoco-max-pop 200
  step experiment_gpu python3 bench/experiment.py --device cuda:0 --runs 10
}
fig5() {  # Fig. 5 on the fast_math build (the default), then on the precise one
  step experiment_gpu_fast python3 bench/experiment.py --device cuda:0 --runs 10 --fast-math \
    --out /tmp/f5-fast-math
  step experiment_gpu python3 bench/experiment.py --device cuda:0 --runs 10 --precise \
    --no-baseline --out /tmp/f5-precise
}
targets() {  # the open speed targets, the fast_math build (the default) then the precise one
  step throughput_fast python3 bench/throughput.py --devices cuda:0 --pops 200 2000 20000 \
    --mujoco-max-pop 0 --fast-math
  step throughput python3 bench/throughput.py --devices cuda:0 --pops 200 2000 20000 \
    --mujoco-max-pop 0 --precise
  if [ -d _baseline ]; then  # a tree of the same era: it takes the same flags
    (cd _baseline && export PYTHONPATH=/tmp/site:$PWD:$OLDPWD && step throughput_baseline \
      python3 bench/throughput.py --devices cuda:0 --pops 200 2000 20000 --mujoco-max-pop 0)
  fi
  step phases python3 bench/phases.py --device cuda:0 --pops 200 1056 4000 --steps 60
  step robustness python3 bench/robustness.py --device cuda:0
  step cpu_vs_cuda python3 bench/cpu_vs_cuda.py --device cuda:0 --population 2000
  step lanes python3 bench/lanes.py --pops 200 1056 4000 --lanes 1 4 8 16
  step lanes_precise python3 bench/lanes.py --pops 200 1056 --lanes 1 8 16 --precise
}
compile_all() {  # the kernels ab and check launch, each in a process of its own, all at once
  # (a block size is a compile of its own, so each is loaded by a launch of the same population
  # and lanes as theirs: "device snakes lanes [audit]", lanes 0 for the default launch)
  local load="import sys, numpy as np; from snakewarp.physics import simulate; \
d, p, l, *audit = sys.argv[1:]; a = np.zeros((int(p), 1, 14, 2), np.float32); \
simulate(a, device=d, lanes=int(l) or None, **({'audit': True} if audit else {}))"
  local t0=$SECONDS pids=() v
  local launches=("cuda:0 200 0" "cuda:0 2000 0" "cuda:0 20000 0"  # ab's populations
                  "cuda:0 2000 1" "cuda:0 400 8" "cuda:0 400 16")  # same_bits' lanes
  for v in "${launches[@]}" "cuda:0 400 4" "cuda:0 1024 0 audit" "cpu 8 1"; do  # and check's
    python3 -c "$load" $v >>"$OUT/log.txt" 2>&1 & pids+=($!)
  done
  if [ -d _baseline ]; then
    for v in "${launches[@]}"; do
      (cd _baseline && PYTHONPATH=/tmp/site:$PWD python3 -c "$load" $v >>"$OUT/log.txt" 2>&1) &
      pids+=($!)
    done
  fi
  wait "${pids[@]}"
  echo "== compile_all: ${#pids[@]} kernels in $((SECONDS - t0)) s" >>"$OUT/log.txt"
}
ab() {  # alternating rounds, so that a drifting clock does not favour either tree
  for r in $(seq "${ROUNDS:-3}"); do
    (cd _baseline && export PYTHONPATH=/tmp/site:$PWD && step "ab_base_r$r" \
      python3 bench/throughput.py --devices cuda:0 --pops 200 2000 --mujoco-max-pop 0)
    step "ab_head_r$r" python3 bench/throughput.py --devices cuda:0 --pops 200 2000 \
      --mujoco-max-pop 0
  done
}
ab_largest() {
  (cd _baseline && export PYTHONPATH=/tmp/site:$PWD && step ab_base_20000 \
    python3 bench/throughput.py --devices cuda:0 --pops 20000 --mujoco-max-pop 0)
  step ab_head_20000 python3 bench/throughput.py --devices cuda:0 --pops 20000 --mujoco-max-pop 0
}
check() {  # what a kernel change must not break on the GPU
  if [ -d _baseline ]; then  # a change meant to keep the bits: the same as the baseline's?
    step same_bits python3 bench/same_bits.py --baseline _baseline --lanes 1 4 8 16
  fi
  step robustness python3 bench/robustness.py --device cuda:0
  step cpu_vs_cuda python3 bench/cpu_vs_cuda.py --device cuda:0 --population 2000
  step lanes python3 bench/lanes.py --pops 200 1056 --lanes 1 4 8 16
}
keep() {  # keep NAME: /tmp/NAME (an experiment) back as $OUT/NAME.tar.xz, no per-generation files
  tar -C /tmp -cJf "$OUT/$1.tar.xz" --exclude=generations "$1"
}
ensemble() {  # Fig. 5 scored as the mean of 4 perturbed trials, drawn anew each generation
  local name=fig5-ensemble${SEED:+-seed$SEED}
  step experiment_ensemble timeout 500 python3 bench/experiment.py --device cuda:0 --runs 10 \
    --no-baseline --set fitness_replicas=4 --set fitness_resample=true \
    --set gp.cache_fitness=false --set seed="${SEED:-0}" --out "/tmp/$name"
  keep "$name"
}
single() {  # Fig. 5 as the paper scores it (one trial a genotype), runs kept
  local name=fig5-gpu${SEED:+-seed$SEED}
  step experiment_gpu python3 bench/experiment.py --device cuda:0 --runs 10 --no-baseline \
    --set seed="${SEED:-0}" --out "/tmp/$name"
  keep "$name"
}
gp() {  # what GP's populations cost: Fig. 5 on the default build, random genotypes' tables
  single
  step throughput_genotypes python3 bench/throughput.py --devices cuda:0 --pops 200 2000 20000 \
    --mujoco-max-pop 0 --tables genotypes
}
stalls() {  # Nsight Compute's warp states per machine instruction ("pop steps [lanes]"; $SHAPES
  # replaces the list), as stalls.tar.xz: each report's details page and source page (bench/
  # stalls.py summarize), and each kernel's machine code with its inlined lines (nvdisasm -gi)
  local ncu v name pids=() shapes=("200 20" "2000 20" "2000 20 4" "20000 10")
  [ -n "${SHAPES:-}" ] && IFS=, read -r -a shapes <<<"$SHAPES"
  ncu=$(command -v ncu || ls /opt/nvidia/nsight-compute/*/ncu | tail -1)
  mkdir -p /tmp/stalls
  for v in "${shapes[@]}"; do  # compile and load each shape first, all at once
    set -- $v; python3 bench/stalls.py run --pop "$1" --steps 1 ${3:+--lanes $3} \
      >>"$OUT/log.txt" 2>&1 & pids+=($!)
  done
  wait "${pids[@]}"
  for v in "${shapes[@]}"; do
    set -- $v; name=/tmp/stalls/p$1${3:+_l$3}
    step "ncu_$1${3:+_l$3}" "$ncu" --clock-control none --kernel-name regex:simulate_snakes \
      --launch-count 1 --set full --import-source no -f -o "$name" \
      python3 bench/stalls.py run --pop "$1" --steps "$2" ${3:+--lanes $3}
    "$ncu" -i "$name.ncu-rep" --page details >"$name.details.txt" 2>&1
    "$ncu" -i "$name.ncu-rep" --page source --csv --print-source cuda,sass >"$name.source.csv" \
      2>&1 || "$ncu" -i "$name.ncu-rep" --page source --csv --print-source sass \
      >"$name.source.csv" 2>&1
    head -c 3000 "$name.details.txt" >>"$OUT/log.txt"
  done
  for v in $(find "${HOME:-/root}/.cache/warp" -name "*simulate_snakes*.cubin"); do
    nvdisasm -g -gi -c "$v" >"/tmp/stalls/$(basename "$v").sass" 2>&1
  done
  cp snakewarp/physics/_kernels.py /tmp/stalls/kernels.py  # summarize --source: the lines profiled
  tar -C /tmp -cJf "$OUT/stalls.tar.xz" --exclude="*.ncu-rep" stalls
}
beside_mujoco_warp() {
  step throughput python3 bench/throughput.py --devices cuda:0 cuda:0+cpu --pops 200 2000 \
    --mujoco-max-pop 2000
}
case "${1:-all}" in
  all) speed; scale ;;
  speed) speed ;;
  scale) scale ;;
  lanes) lanes ;;
  fig5) fig5 ;;
  targets) targets ;;
  ab) compile_all; ab; ab_largest ;;
  check) compile_all; check; beside_mujoco_warp ;;
  ab+check) compile_all; ab; check; ab_largest; beside_mujoco_warp ;;
  quick) compile_all; ab; check; ab_largest ;;
  brief) compile_all; check; ROUNDS=1 ab ;;
  verify) compile_all; check ;;
  agreement) step cpu_vs_cuda python3 bench/cpu_vs_cuda.py --device cuda:0 --population 2000 \
      --precise
    step cpu_vs_cuda_fast python3 bench/cpu_vs_cuda.py --device cuda:0 --population 2000 \
      --fast-math ;;
  gp) gp ;;
  ensemble) ensemble ;;
  pair) single; ensemble ;;  # both Fig. 5 scorings from seed SEED (default 0), ~5 min
  single) single ;;  # Fig. 5 scored on one trial from seed SEED, runs kept (~2 min)
  gp+lanes) gp; step lanes_2000 python3 bench/lanes.py --pops 2000 --lanes 2 4 8 16 ;;
  stalls) stalls ;;
  record) gp
    step throughput python3 bench/throughput.py --devices cuda:0 --pops 200 2000 20000 \
      --mujoco-max-pop 0
    check ;;
  options) step cuda_options python3 bench/cuda_options.py --pops 200 2000 20000 --steps 30 \
    --variants stored computed precise shared reg168 lanes2 lanes2_reg200 lanes2_reg168 \
    prefetch0 prefetch1 prefetch2 ;;
esac
cat "$OUT/log.txt"
