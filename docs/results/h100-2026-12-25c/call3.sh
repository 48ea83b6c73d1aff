source bench/device_run.sh none >/dev/null
compile_all
ab
ab_largest
step experiment timeout 200 python3 bench/experiment.py --device cuda:0
step fallback timeout 220 python3 _k1/fallback.py
