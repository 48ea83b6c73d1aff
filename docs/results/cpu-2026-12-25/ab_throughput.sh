# One busy core each, this tree and the one in _baseline/ in turn: ROUNDS rounds (default 3) of
# bench/throughput.py --devices cpu --pops 32 --repeat 4 --cpu-threads 1 each. From the root:
#   bash docs/results/cpu-2026-12-25/ab_throughput.sh
for r in $(seq "${ROUNDS:-3}"); do
  echo "## round $r baseline $(date +%H:%M:%S) load $(cut -d' ' -f1 /proc/loadavg)"
  (cd _baseline && PYTHONPATH=$PWD python3 bench/throughput.py --devices cpu --pops 32 --repeat 4 \
    --cpu-threads 1 2>&1 | grep -v CUDA)
  echo "## round $r this tree $(date +%H:%M:%S) load $(cut -d' ' -f1 /proc/loadavg)"
  python3 bench/throughput.py --devices cpu --pops 32 --repeat 4 --cpu-threads 1 2>&1 | grep -v CUDA
done
