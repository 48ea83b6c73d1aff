"""Time the paper's Fig. 5 experiment (R runs x LMS and canonical, up to 40 generations x 200)
with every run's population evaluated in one launch per generation, and report the effort ratio.

    python bench/experiment.py [--device cuda:0 | --devices cuda:0,cuda:1] [--runs 10]
        [--set fitness_replicas=4 --set fitness_resample=true --set gp.cache_fitness=false]

Baseline measured in the same run: the first generation of all runs simulated one launch per
run (what running the runs one after the other would cost), against the one batched launch.
``--no-baseline`` skips it. ``--processes 1`` keeps every run's GP work in this process (the
baseline of ``snakewarp.host_processes``).
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import lpcsg  # noqa: E402
from bench.block_dim import warm_up  # noqa: E402
from bench.throughput import add_precise_option  # noqa: E402
from lpcsg import stats  # noqa: E402
from snakewarp.config import EvolveConfig, merge, parse_sets  # noqa: E402
from snakewarp.evaluate import SnakeEvaluator  # noqa: E402
from snakewarp.experiment import host_processes, plan_experiment, run_local, spread  # noqa: E402
from snakewarp.rundir import read_json  # noqa: E402


def generation_zero(specs, grammar: lpcsg.Grammar, cfg: EvolveConfig,
                    device: str) -> tuple[float, float]:
    """Seconds to simulate generation 0 of every run one launch per run, and in one launch."""
    ev = SnakeEvaluator.from_config(merge(cfg, {"device": device}))
    pops = []
    for s in specs:
        engine = lpcsg.GPEngine(grammar, s.cfg.gp)
        pops.append([lpcsg.phenotype(t) for t in engine.ask(engine.init(s.cfg.seed))])
    t0 = time.perf_counter()
    for p in pops:
        ev(p)
    t_separate = time.perf_counter() - t0
    t0 = time.perf_counter()
    ev([x for p in pops for x in p])
    return t_separate, time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--devices", default=None, help="comma-separated, one worker each")
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--population", type=int, default=200)
    ap.add_argument("--generations", type=int, default=40)
    ap.add_argument("--steps", type=int, default=180)
    ap.add_argument("--name", default="fig5-any")
    ap.add_argument("--out", default=None, help="keep the experiment here (default: temp)")
    add_precise_option(ap)
    ap.add_argument("--processes", type=int, default=None,
                    help="host processes for the runs' GP work (default: run_local's)")
    ap.add_argument("--no-baseline", action="store_true",
                    help="skip the one-launch-per-run baseline of generation 0")
    ap.add_argument("--set", action="append", metavar="FIELD=VALUE", dest="sets",
                    help="any EvolveConfig field by its dotted path, the value read as YAML "
                    "(repeatable; as snakewarp experiment --set)")
    args = ap.parse_args(argv)
    devices = args.devices.split(",") if args.devices else [args.device]
    cfg = merge(EvolveConfig(), {"device": devices[0], "gp.population_size": args.population,
                                 "gp.max_generations": args.generations,
                                 "snake.n_steps": args.steps, "snake.fast_math": not args.precise,
                                 **parse_sets(args.sets)})
    grammar_text = (ROOT / "grammars" / "snake.bnf").read_text()
    grammar = lpcsg.Grammar.from_text(grammar_text)

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out or Path(tmp) / args.name)
        specs = spread(plan_experiment(args.name, out, grammar_text, args.runs, cfg), devices)
        for d in devices:  # compile and load kernels outside the timing
            warm_up(d, len(specs) * args.population, not args.precise)
        if not args.no_baseline:
            t_separate, t_batched = generation_zero(specs, grammar, cfg, devices[0])

        processes = host_processes(specs) if args.processes is None else args.processes
        t0 = time.perf_counter()
        run_local(specs, processes=processes)
        total = time.perf_counter() - t0

        curves, evals, gens, simulated = {}, {}, {}, 0
        for s in specs:
            ckpt = read_json(Path(s.path) / "checkpoint.json")
            v = s.cfg.gp.variant
            curves.setdefault(v, []).append([h["best"] for h in ckpt["history"]])
            evals.setdefault(v, []).append([h["evaluations"] for h in ckpt["history"]])
            gens.setdefault(v, []).append(len(ckpt["history"]))
            simulated += ckpt["history"][-1]["evaluations"] * s.cfg.fitness_replicas

    target, M, G = cfg.gp.target_fitness, args.population, args.generations + 1
    print(f"\n{args.name}: {args.runs} runs x {list(curves)} on {','.join(devices)}, "
          f"population {M}, up to {args.generations} generations, {args.steps}-step trials")
    print(f"total wall time {total:.1f} s ({processes} host processes for the runs' GP work"
          f"{', precise GPU build' if args.precise else ''})")
    # runs that evolve differently simulate different numbers of new genotypes: per trial, the
    # wall time compares across them
    print(f"evaluated {simulated} snake-trials of new genotypes ({1e3 * total / simulated:.2f} "
          "ms of wall time each; those whose tables are the same simulated once)")
    if not args.no_baseline:
        print(f"generation 0 of all {len(specs)} runs: {t_separate:.2f} s as {len(specs)} "
              f"launches, {t_batched:.2f} s as one launch  (x{t_separate / t_batched:.1f})")
    print(f"\n{'variant':10s} {'success':>8s} {'mean gens':>10s} {'I_min z=0.9':>12s} "
          f"{'at gen':>7s} {'mean evals to success':>22s}")
    effort = {}
    for v, cs in curves.items():
        P = stats.probability_of_success(cs, target, G)
        i_min, i_star = stats.minimum_effort(P, M, 0.9)
        mean_ev, n_succ = stats.mean_evaluations_to_success(evals[v], cs, target)
        effort[v] = i_min
        print(f"{v:10s} {n_succ:4d}/{len(cs):<3d} {sum(gens[v]) / len(cs):10.1f} "
              f"{i_min:12.0f} {str(i_star):>7s} {mean_ev:22.0f}")
    if {"lms", "canonical"} <= set(effort):
        ratio = stats.effort_ratio(effort["canonical"], effort["lms"])
        why = {0.0: " (LMS never succeeded)", math.inf: " (canonical never succeeded)"}.get(
            ratio, " (neither succeeded)" if math.isnan(ratio) else "")
        print(f"\neffort ratio canonical / LMS: {ratio:.2f}{why}  (paper: ~1.6)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
