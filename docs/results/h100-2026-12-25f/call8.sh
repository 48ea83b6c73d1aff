source bench/device_run.sh none >/dev/null
step throughput python3 bench/throughput.py --devices cuda:0 --pops 200 2000 20000 --mujoco-max-pop 0
step lanes_r1 python3 bench/lanes.py --pops 1056 1584 2000 2112 --lanes 4 8
step lanes_r2 python3 bench/lanes.py --pops 2000 --lanes 4 8 16
step lanes_r3 python3 bench/lanes.py --pops 1056 1584 2000 2112 --lanes 4 8
