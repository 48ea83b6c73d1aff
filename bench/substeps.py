"""Convergence of reference-gait fitness with the number of physics substeps.

    python bench/substeps.py [--substeps 10 20 40 80] [--replicas 8] [--steps 180]
    python bench/substeps.py --runs EXPERIMENT_DIR [--substeps 20 40 80] [--replicas 4]
    python bench/substeps.py --substeps 20 40 80 160 320 --replicas 16 --mujoco 0.0001 0.00005
    python bench/substeps.py --gaits rolling --substeps 10 20 40 80 160 320 \
        --mujoco 0.001 0.0005 0.00025 0.0001 0.00005

Fitness = 100 * displacement / (2 * body_length), as in the paper. Each reference gait of
``snakewarp.gaits.REFERENCE_GAITS`` is run as an ensemble of ``replicas`` copies
(``snakewarp.gaits.perturbed_copies``: copy 0 exact, the others perturbed by 1 mrad): some gaits
are chaotic (a 0.1 mrad change moves their end point by tens of percent), so a single run says
nothing about convergence; the ensemble mean does.
Prints a Markdown table: mean fitness +- standard error per substep count, and the relative change
of the mean when the substeps double. The default substep count is the smallest N for which every
gait's mean changes by < 5 % from N to 2N, or by less than two standard errors for chaotic gaits.

``--mujoco 0.0001 0.00005`` adds MuJoCo's fitness of the same ensembles at those timesteps (s; the
``mujoco`` extra, a few minutes a timestep on 2 cores), the reference the substeps converge to or
not, and with several timesteps MuJoCo's own change from each to the next by the same rule: how
fast the trusted engine converges in its step, beside this one's. ``--gaits`` takes a subset.

``--runs DIR`` takes the best-of-run gaits of the run directories under DIR instead (with their
own recorded robot): evolution selects whatever its step size over-rewards, so this shows how
much of an evolved fitness survives a finer step (summary: median fitness per substep count).
``--phenotypes`` takes gaits written as phenotypes (two prefix expressions of ``time`` and
``segment_id`` joined by " ; ", as ``snakewarp show`` prints them), and ``--self-friction MU``
sets the friction between two segments in both engines (``SnakeConfig.self_friction``; 0:
frictionless); ``--set snake.FIELD=VALUE`` changes any other setting of the robot in both, as
``snakewarp evolve`` takes it (the convergence study of your own robot). The upright arc whose
self contacts creep at the default step:

    python bench/substeps.py --phenotypes "(- segment_id time) ; 3.1416" --replicas 1 \
        --substeps 20 40 80 160 320 --mujoco 0.0001 [--self-friction 0]
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from snakewarp.config import ConfigError, snake_with_sets
from snakewarp.fitness import fitness
from snakewarp.gaits import REFERENCE_GAITS, perturbed_copies
from snakewarp.physics import simulate
from snakewarp.snake import SnakeConfig


def converged_from(counts: list[int], passed: dict[int, bool]) -> int | None:
    """The smallest of ``counts`` whose step to the next count and every later step passed
    (``passed[n]``: the step from n to the count after it), or None. A gait can hold still over
    one doubling and move again over the next (the upright arc: 3 % from 40 to 80 substeps, 79 %
    from 80 to 160), so one passing step is not convergence."""
    for k, n in enumerate(counts[:-1]):
        if all(passed[m] for m in counts[k:-1]):
            return n
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--substeps", nargs="+", type=int, default=[10, 20, 40, 80])
    ap.add_argument("--replicas", type=int, default=8)
    ap.add_argument("--steps", type=int, default=180)
    ap.add_argument("--gaits", default=None,
                    help="comma-separated subset of REFERENCE_GAITS (default: all but zero)")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--runs", type=Path, default=None,
                    help="best-of-run gaits of the run directories under this one")
    ap.add_argument("--phenotypes", nargs="+", default=None, metavar="PHENOTYPE",
                    help='gaits as phenotypes, "HORIZONTAL ; VERTICAL" prefix expressions')
    ap.add_argument("--self-friction", type=float, default=None, metavar="MU",
                    help="friction between two segments in both engines (default: as against "
                         "the ground)")
    ap.add_argument("--mujoco", nargs="*", type=float, default=[], metavar="TIMESTEP",
                    help="also MuJoCo's fitness of the same ensembles at these timesteps (s)")
    ap.add_argument("--set", action="append", default=None, metavar="snake.FIELD=VALUE",
                    help="a SnakeConfig field for both engines, as snakewarp evolve takes it")
    args = ap.parse_args()

    def robot(snake: SnakeConfig) -> SnakeConfig:
        try:
            return snake_with_sets(snake, args.set)
        except ConfigError as err:
            ap.error(str(err))

    if args.replicas < 1:
        ap.error(f"--replicas must be >= 1, got {args.replicas}")
    import warp as wp

    wp.config.quiet = True
    if args.runs is not None:
        from bench.vs_mujoco import evolved_gaits

        base, names, tables = evolved_gaits(args.runs)
        base = robot(base)
    elif args.phenotypes is not None:
        from snakewarp.controller import angle_table

        base, names = robot(SnakeConfig(n_steps=args.steps)), args.phenotypes
        try:
            tables = angle_table(names, base)
        except ValueError as err:  # ControllerError, or an expression that does not parse
            ap.error(f"--phenotypes: {err}")
    else:
        names = [n for n in REFERENCE_GAITS if n != "zero"]
        if args.gaits is not None:
            asked = args.gaits.split(",")
            unknown = sorted(set(asked) - set(names))
            if unknown:
                ap.error(f"--gaits: unknown gait(s) {', '.join(unknown)}; "
                         f"known: {', '.join(names)}")
            names = asked
        base = robot(SnakeConfig(n_steps=args.steps))
        tables = np.stack([REFERENCE_GAITS[n](base) for n in names])
    if args.self_friction is not None:
        base = SnakeConfig.model_validate(base.model_dump() | {"self_friction": args.self_friction})
    tables = perturbed_copies(tables, args.replicas)

    def mean_sem(com: np.ndarray, snake: SnakeConfig) -> tuple[np.ndarray, np.ndarray]:
        """Each gait's mean fitness over its copies and the mean's standard error, [gaits]."""
        f = fitness(com, snake).reshape(len(names), args.replicas)
        if args.replicas == 1:  # one exact trajectory: no spread to estimate
            return f[:, 0], np.zeros(len(names))
        return f.mean(axis=1), f.std(axis=1, ddof=1) / np.sqrt(args.replicas)

    def change(a: tuple[float, float], b: tuple[float, float]) -> tuple[str, bool]:
        """The relative change of a gait's mean from (mean, sem) a to b, and whether it meets the
        rule: under 5 % or within two standard errors."""
        rel = abs(b[0] - a[0]) / max(abs(b[0]), 1.0)
        passed = bool(rel < 0.05 or abs(b[0] - a[0]) < 2.0 * np.hypot(a[1], b[1]))
        return f"{100 * rel:.0f}%{'' if passed else ' ✗'}", passed

    means, sems, secs = {}, {}, {}
    for n in args.substeps:
        snake = base.model_copy(update={"substeps": n})
        t0 = time.perf_counter()
        means[n], sems[n] = mean_sem(simulate(tables, snake, device=args.device).com, snake)
        secs[n] = time.perf_counter() - t0
    mj_cells, mj_stats = {}, []
    if args.mujoco:
        from snakewarp.mujoco_twin import simulate_mujoco

        for ts in args.mujoco:
            t0 = time.perf_counter()
            m, e = mean_sem(simulate_mujoco(tables, base, timestep=ts), base)
            mj_cells[f"MuJoCo {ts * 1e3:g} ms"] = (
                [f"{a:.1f} ± {b:.1f}" for a, b in zip(m, e)], time.perf_counter() - t0)
            mj_stats.append((ts, m, e))
        for (ta, ma, ea), (tb, mb, eb) in itertools.pairwise(mj_stats):
            mj_cells[f"MuJoCo {ta * 1e3:g}->{tb * 1e3:g} ms"] = (
                [change((ma[g], ea[g]), (mb[g], eb[g]))[0] for g in range(len(names))], None)
    subs = args.substeps
    print(
        "| gait | "
        + " | ".join(f"{n} substeps ({base.dt_control_s / n * 1e3:.3g} ms)" for n in subs)
        + " | "
        + " | ".join(f"{a}->{b}" for a, b in itertools.pairwise(subs))
        + "".join(f" | {k}" for k in mj_cells)
        + " |"
    )
    print("|---" * (1 + 2 * len(subs) - 1 + len(mj_cells)) + "|")
    ok = {n: True for n in subs[:-1]}
    for g, name in enumerate(names):
        cells = [f"{means[n][g]:.1f} ± {sems[n][g]:.1f}" for n in subs]
        changes = []
        for a, b in itertools.pairwise(subs):
            cell, passed = change((means[a][g], sems[a][g]), (means[b][g], sems[b][g]))
            ok[a] &= passed
            changes.append(cell)
        print(f"| {name} | " + " | ".join(cells) + " | " + " | ".join(changes)
              + "".join(f" | {c[g]}" for c, _ in mj_cells.values()) + " |")
    print(
        "| wall s | " + " | ".join(f"{secs[n]:.1f}" for n in subs) + " |" + " |" * (len(subs) - 1)
        + "".join(" |" if s is None else f" {s:.1f} |" for _, s in mj_cells.values())
    )
    if args.runs is not None:
        print("\nmedian fitness over the gaits: " + ", ".join(
            f"{np.median(means[n]):.1f} at {n}" for n in subs))
    first = converged_from(subs, ok)
    print(
        f"\nsmallest substep count from which every doubling in range changes every gait by <5% "
        f"(or < 2 SE): {'none in range' if first is None else first}"
    )


if __name__ == "__main__":
    main()
