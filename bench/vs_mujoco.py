"""Cross-check snakewarp's physics against MuJoCo on the reference gaits.

Both engines get the same SnakeConfig and the same angle tables (``snakewarp.gaits``); for each
gait the table gives the speed of the centre of mass over the trial (m/s, horizontal
displacement / trial time, as the fitness uses) and its heading (degrees of the displacement from
the initial body axis, +x towards the head, counterclockwise seen from above), the ratio of
speeds, the heading difference, each engine's rank of the gaits by speed, and PASS/FAIL against
the targets of issue 3: speed within +-50 %, heading within 30 degrees, the same ranking (order
against every gait whose MuJoCo speed differs by more than 25 %).

MuJoCo is run at two timesteps (``--timestep`` and half of it, unless ``--no-spread``); the
"mj drift" columns say how much the reference itself moves with its own step, so a FAIL on a
gait the reference cannot pin down is told apart from a FAIL of snakewarp. A second table holds
a few postures still for 2 s (MuJoCo at half the timestep, where its servo is stiffest) and gives
each engine's shape error against the exact kinematic pose: it checks joints, servos, friction
and self-contact without the chaos of locomotion.

    python bench/vs_mujoco.py [--device cpu] [--timestep 0.0001] [--gaits a,b] [--json out.json]
                              [--substeps N] [--set snake.FIELD=VALUE ...]

``--set`` changes the robot of both engines, as ``snakewarp evolve`` takes it
(``--set snake.max_torque_nm=50``: servos of 25x the torque).

``--runs DIR`` compares evolved gaits instead: the best-of-run genotype of every run directory
under DIR (a run or a whole experiment), driven by its own recorded settings. Evolution selects
whatever its simulator over-rewards, so this is the stricter test: how much of an evolved gait's
speed is physics that another engine also finds.

    python bench/vs_mujoco.py --runs runs/fig5-any --no-spread --no-poses
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

_ROOT = Path(__file__).resolve().parents[1]
if str(_ROOT) not in sys.path:  # run as a script from anywhere
    sys.path.insert(0, str(_ROOT))

from snakewarp.mujoco_twin import MujocoSnakeOptions, simulate_mujoco
from snakewarp.gaits import REFERENCE_GAITS, perturbed_copies
from snakewarp.config import ConfigError, snake_with_sets
from snakewarp.snake import SnakeConfig

SPEED_TOLERANCE = 0.5  # relative, +-50 %
HEADING_TOLERANCE_DEG = 30.0
STILL_M = 0.01  # a displacement under 1 cm over the trial counts as not travelling
RANK_MARGIN = 0.25  # gaits whose MuJoCo speeds are closer than 25 % are not ranked


@dataclass(frozen=True)
class Motion:
    """Displacement summary of one trial: speed (m/s), heading (deg), distance (m)."""

    speed_m_s: float
    heading_deg: float
    distance_m: float


@dataclass(frozen=True)
class GaitRow:
    """One line of the comparison table."""

    gait: str
    snakewarp: Motion
    mujoco: Motion
    mujoco_half_step: Motion | None
    speed_ratio: float
    heading_diff_deg: float
    rank_snakewarp: int
    rank_mujoco: int
    speed_ok: bool
    heading_ok: bool
    rank_ok: bool
    snakewarp_sem: float = 0.0  # standard error of the speed over the copies (m/s; 0: one)
    mujoco_sem: float = 0.0

    @property
    def passed(self) -> bool:
        return self.speed_ok and self.heading_ok and self.rank_ok


def motion(com: np.ndarray, trial_s: float) -> Motion:
    """com: [steps + 1, 3] (m) -> speed, heading and distance of the horizontal displacement."""
    d = np.asarray(com[-1], dtype=np.float64) - np.asarray(com[0], dtype=np.float64)
    dist = float(math.hypot(d[0], d[1]))
    return Motion(dist / trial_s, float(math.degrees(math.atan2(d[1], d[0]))), dist)


def ensemble_motion(coms: np.ndarray, trial_s: float) -> tuple[Motion, float]:
    """coms: [copies, steps + 1, 3] (m) of one gait's perturbed copies -> (mean speed, heading
    of the mean displacement, mean distance; standard error of the speed in m/s, 0 for one
    copy)."""
    ms = [motion(c, trial_s) for c in coms]
    d = np.mean([np.asarray(c[-1], np.float64) - np.asarray(c[0], np.float64) for c in coms], 0)
    speeds = np.array([m.speed_m_s for m in ms])
    sem = float(speeds.std(ddof=1) / math.sqrt(len(ms))) if len(ms) > 1 else 0.0
    dist = float(np.mean([m.distance_m for m in ms]))
    return Motion(dist / trial_s, float(math.degrees(math.atan2(d[1], d[0]))), dist), sem


def heading_diff(a_deg: float, b_deg: float) -> float:
    """Signed smallest difference a - b of two headings, in (-180, 180] degrees."""
    d = (a_deg - b_deg + 180.0) % 360.0 - 180.0
    return 180.0 if d == -180.0 else d


def speed_ranks(speeds: list[float]) -> list[int]:
    """1 = fastest. Ties share the better rank."""
    order = sorted(speeds, reverse=True)
    return [order.index(v) + 1 for v in speeds]


def compare(
    names: list[str],
    sw: list[Motion],
    mj: list[Motion],
    mj_half: list[Motion] | None = None,
    sems: tuple[list[float], list[float]] | None = None,
) -> list[GaitRow]:
    """Rows of the table from both engines' motions, in the order of ``names``.

    Gaits that do not travel in either engine (under STILL_M) are ranked as equal last and
    have no heading to compare; such a gait passes when it is still in both engines.
    ``rank_ok``: the gait is faster or slower than each other gait in snakewarp as it is in
    MuJoCo, for every pair whose MuJoCo speeds differ by more than RANK_MARGIN (closer pairs are
    within the reference's own uncertainty and are not ranked). ``sems``: the standard errors
    of both engines' speeds (m/s) where the motions are ensemble means (``ensemble_motion``).
    """

    def rankable(ms: list[Motion]) -> list[float]:
        return [m.speed_m_s if m.distance_m >= STILL_M else 0.0 for m in ms]

    v_sw, v_mj = rankable(sw), rankable(mj)
    r_sw = speed_ranks(v_sw)
    r_mj = speed_ranks(v_mj)

    def order_agrees(k: int) -> bool:
        # Same order as MuJoCo against every gait whose MuJoCo speed is clearly different.
        for m in range(len(names)):
            gap = abs(v_mj[k] - v_mj[m])
            clear = m != k and gap > RANK_MARGIN * max(v_mj[k], v_mj[m])
            if clear and (v_sw[k] > v_sw[m]) != (v_mj[k] > v_mj[m]):
                return False
        return True

    rows = []
    for k, name in enumerate(names):
        a, b = sw[k], mj[k]
        still_a, still_b = a.distance_m < STILL_M, b.distance_m < STILL_M
        ratio = a.speed_m_s / b.speed_m_s if b.speed_m_s > 0 else math.inf
        dh = heading_diff(a.heading_deg, b.heading_deg)
        if still_a and still_b:
            speed_ok = heading_ok = True
            dh = math.nan
        else:
            speed_ok = abs(ratio - 1.0) <= SPEED_TOLERANCE
            heading_ok = not (still_a or still_b) and abs(dh) <= HEADING_TOLERANCE_DEG
        rows.append(
            GaitRow(
                gait=name,
                snakewarp=a,
                mujoco=b,
                mujoco_half_step=None if mj_half is None else mj_half[k],
                speed_ratio=ratio,
                heading_diff_deg=dh,
                rank_snakewarp=r_sw[k],
                rank_mujoco=r_mj[k],
                speed_ok=speed_ok,
                heading_ok=heading_ok,
                rank_ok=order_agrees(k),
                snakewarp_sem=0.0 if sems is None else sems[0][k],
                mujoco_sem=0.0 if sems is None else sems[1][k],
            )
        )
    return rows


STATIC_POSES: dict[str, tuple[str, float]] = {
    "arc_h0.2": ("h", 0.2),
    "s_curve_h0.5": ("h_wave", 0.5),
    "lift_head_v0.4": ("v_head", 0.4),
    "coil_h_limit": ("h", math.inf),
}
"""Held postures for the pose check: name -> (kind, angle in rad; inf = the joint limit)."""


def static_pose_table(name: str, snake: SnakeConfig, steps: int = 40) -> np.ndarray:
    """[steps, joints, 2] table holding STATIC_POSES[name] from t = 0."""
    kind, angle = STATIC_POSES[name]
    angle = min(angle, snake.joint_limit_rad)
    row = np.zeros((snake.n_joints, 2))
    if kind == "h":
        row[:, 0] = angle
    elif kind == "h_wave":
        row[:, 0] = angle * np.sin(2 * np.pi * np.arange(snake.n_joints) / snake.n_joints)
    elif kind == "v_head":
        row[:2, 1] = angle
    else:
        raise ValueError(f"bench/vs_mujoco.py: unknown pose kind {kind!r}")
    return np.repeat(row[None], steps, axis=0).astype(np.float32)


def chain_pose(row: np.ndarray, snake: SnakeConfig) -> np.ndarray:
    """Sphere centres [n_segments, 3] (m) of the chain whose joints sit exactly at ``row``
    [joints, 2] (rad): R_(j+1) = R_j Rz(h_j) Ry(v_j), neighbours touching at the joint."""

    def rz(a: float) -> np.ndarray:
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def ry(a: float) -> np.ndarray:
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])

    r = snake.radius_m
    x = [np.zeros(3)]
    rot = np.eye(3)
    for h, v in np.asarray(row, dtype=np.float64):
        nxt = rot @ rz(h) @ ry(v)
        x.append(x[-1] + rot @ [-r, 0.0, 0.0] - nxt @ [r, 0.0, 0.0])
        rot = nxt
    return np.array(x)


def shape_error(a: np.ndarray, b: np.ndarray) -> float:
    """RMS difference (m) of all sphere-to-sphere distances of two poses [n, 3]: zero for the
    same shape wherever it lies and however it is turned."""
    da = np.linalg.norm(a[:, None] - a[None], axis=-1)
    db = np.linalg.norm(b[:, None] - b[None], axis=-1)
    iu = np.triu_indices(len(a), 1)
    return float(np.sqrt(np.mean((da[iu] - db[iu]) ** 2)))


def pose_check(snake: SnakeConfig, device: str, timestep: float) -> str:
    """Hold each of STATIC_POSES for 2 s in both engines; table of the final shapes' RMS
    distance errors (mm) against the exact kinematic pose and against each other."""
    from snakewarp.physics import simulate

    names = list(STATIC_POSES)
    tables = np.stack([static_pose_table(n, snake) for n in names])
    sw = np.asarray(simulate(tables, snake, device=device, record="segments").segments)[:, -1]
    mj = simulate_mujoco(tables, snake, timestep=timestep, record="segments")[:, -1]
    lines = [f"{'held pose (2 s)':20s} {'sw-exact':>9s} {'mj-exact':>9s} {'sw-mj':>9s}  (RMS mm)"]
    for k, n in enumerate(names):
        exact = chain_pose(tables[k, -1], snake)
        lines.append(
            f"{n:20s} {1e3 * shape_error(sw[k], exact):9.1f} "
            f"{1e3 * shape_error(mj[k], exact):9.1f} {1e3 * shape_error(sw[k], mj[k]):9.1f}"
        )
    return "\n".join(lines)


def format_table(rows: list[GaitRow]) -> str:
    """Plain-text table, one line per gait, then a summary line."""
    head = (
        f"{'gait':20s} {'sw m/s':>7s} {'mj m/s':>7s} {'ratio':>6s} "
        f"{'sw deg':>7s} {'mj deg':>7s} {'d deg':>6s} {'rk sw':>5s} {'rk mj':>5s} "
        f"{'mj drift':>14s}  result"
    )
    spread = any(r.snakewarp_sem or r.mujoco_sem for r in rows)
    if spread:
        head = head.replace("mj m/s", "mj m/s    sw +-    mj +-", 1)
    lines = [head, "-" * len(head)]
    for r in rows:
        drift = ""
        if r.mujoco_half_step is not None:
            h = r.mujoco_half_step
            if max(h.distance_m, r.mujoco.distance_m) < STILL_M:
                drift = "still"
            else:
                rel = h.speed_m_s / r.mujoco.speed_m_s if r.mujoco.speed_m_s > 0 else math.inf
                drift = f"x{rel:.2f} {heading_diff(h.heading_deg, r.mujoco.heading_deg):+5.0f}d"
        ratio = "still" if math.isnan(r.heading_diff_deg) else f"{r.speed_ratio:6.2f}"

        def deg(m: Motion) -> str:
            return "-" if m.distance_m < STILL_M else f"{m.heading_deg:7.1f}"

        dh = "-" if math.isnan(r.heading_diff_deg) else f"{r.heading_diff_deg:+6.1f}"
        fails = [
            n
            for n, ok in (("speed", r.speed_ok), ("heading", r.heading_ok), ("rank", r.rank_ok))
            if not ok
        ]
        sem = f" {r.snakewarp_sem:8.4f} {r.mujoco_sem:8.4f}" if spread else ""
        lines.append(
            f"{r.gait:20s} {r.snakewarp.speed_m_s:7.4f} {r.mujoco.speed_m_s:7.4f}{sem} "
            f"{ratio:>6s} {deg(r.snakewarp):>7s} {deg(r.mujoco):>7s} "
            f"{dh:>6s} {r.rank_snakewarp:5d} {r.rank_mujoco:5d} {drift:>14s}  "
            + ("PASS" if not fails else "FAIL (" + ", ".join(fails) + ")")
        )
    n_pass = sum(r.passed for r in rows)
    same_order = all(r.rank_ok for r in rows)
    lines.append(
        f"{n_pass}/{len(rows)} gaits pass; ranking by speed "
        + ("the same" if same_order else "differs")
        + f" (pairs whose MuJoCo speeds differ by > {RANK_MARGIN:.0%})"
    )
    return "\n".join(lines)


def evolved_gaits(root: Path) -> tuple[SnakeConfig, list[str], np.ndarray]:
    """Best-of-run gaits of every run directory under ``root``: (their common robot, names
    relative to ``root``, angle tables [runs, steps, joints, 2])."""
    import lpcsg
    from snakewarp.controller import angle_table
    from snakewarp.replay import load_genotype

    dirs = sorted(p.parent for p in root.rglob("checkpoint.json"))
    if not dirs:
        raise SystemExit(f"bench/vs_mujoco.py: {root}: no run directory (checkpoint.json) under it")
    genotypes = [load_genotype(d) for d in dirs]
    snake = genotypes[0].cfg.snake
    for g in genotypes:
        if g.cfg.snake != snake:
            raise SystemExit(f"bench/vs_mujoco.py: {g.source} has another robot than "
                             f"{genotypes[0].source}; compare them separately")
    names = [str(d.relative_to(root)) if d != root else d.name for d in dirs]
    return snake, names, angle_table([lpcsg.phenotype(g.tree) for g in genotypes], snake)


def run(
    snake: SnakeConfig,
    names: list[str],
    tables: np.ndarray,
    device: str = "cpu",
    timestep: float = 0.0001,
    spread: bool = True,
    options: MujocoSnakeOptions = MujocoSnakeOptions(),
    copies: int = 1,
) -> tuple[list[GaitRow], dict[str, float]]:
    """Simulate the gaits ``names`` (angle tables [gaits, steps, joints, 2]) in both engines
    (MuJoCo with ``options``). With ``copies`` > 1 each gait is an ensemble of that many
    copies (``perturbed_copies``: copy 0 exact, the others with 1 mrad of noise) and its row
    compares the ensemble means; a table of zeros stays exact in every copy (noise on it
    would measure the response to jitter, not a gait). Returns rows and wall seconds."""
    from snakewarp.physics import simulate

    still = np.repeat(~np.asarray(tables).any(axis=(1, 2, 3)), copies)
    tables = perturbed_copies(tables, copies)
    tables[still] = 0.0
    t0 = time.perf_counter()
    rollout = simulate(tables, snake, device=device)
    t1 = time.perf_counter()
    com_mj = simulate_mujoco(tables, snake, timestep=timestep, options=options)
    t2 = time.perf_counter()
    com_half = (simulate_mujoco(tables, snake, timestep=0.5 * timestep, options=options)
                if spread else None)
    t3 = time.perf_counter()

    def per_gait(coms: np.ndarray) -> tuple[list[Motion], list[float]]:
        out = [ensemble_motion(c, snake.trial_s)
               for c in np.asarray(coms).reshape(len(names), copies, *coms.shape[1:])]
        return [m for m, _ in out], [s for _, s in out]

    sw, sw_sem = per_gait(np.asarray(rollout.com))
    mj, mj_sem = per_gait(com_mj)
    half = None if com_half is None else per_gait(com_half)[0]
    seconds = {"snakewarp_s": t1 - t0, "mujoco_s": t2 - t1, "mujoco_half_step_s": t3 - t2}
    return compare(names, sw, mj, half, (sw_sem, mj_sem) if copies > 1 else None), seconds


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--device", default="cpu", help="snakewarp device (cpu, cuda:0)")
    p.add_argument(
        "--timestep",
        type=float,
        default=0.0001,
        help="MuJoCo timestep in s (must divide dt_control_s); default 0.1 ms",
    )
    p.add_argument("--gaits", default="", help="comma-separated subset of REFERENCE_GAITS")
    p.add_argument("--runs", type=Path, default=None,
                   help="compare the best-of-run gaits of the run directories under this one")
    p.add_argument(
        "--no-spread", action="store_true", help="skip the second MuJoCo run at half the timestep"
    )
    p.add_argument("--no-poses", action="store_true", help="skip the held-pose check")
    p.add_argument("--substeps", type=int, default=None,
                   help="snakewarp substeps per control step (default: the robot's own)")
    p.add_argument("--rolling-resistance", type=float, default=None, metavar="M",
                   help="rolling resistance length in m for both engines (SnakeConfig."
                        "rolling_resistance_m; default: the robot's own, 0)")
    p.add_argument("--noslip", type=int, default=0, metavar="N",
                   help="MuJoCo no-slip iterations per step (removes the creep of its soft "
                        "friction; default 0, MuJoCo's own default)")
    p.add_argument("--self-friction", type=float, default=None, metavar="MU",
                   help="friction between two spheres of the snake in both engines (SnakeConfig."
                        "self_friction; default: the robot's own, as against the ground); 0 "
                        "makes self contacts frictionless")
    p.add_argument("--mujoco-self-friction", type=float, default=None, metavar="MU",
                   help="the same in MuJoCo alone (snakewarp keeps the robot's own)")
    p.add_argument("--self-static-friction", action=argparse.BooleanOptionalAction, default=None,
                   help="snakewarp holds sticking self contacts at the position level or not "
                        "(SnakeConfig.self_static_friction; default: the robot's own, runs stored "
                        "before the field without; MuJoCo's soft contacts as ever)")
    p.add_argument("--copies", type=int, default=1, metavar="N",
                   help="compare ensemble means of N copies of each gait, copy 0 exact and the "
                        "others with 1 mrad of noise, in both engines (chaotic gaits: one "
                        "trajectory is one sample); default 1, the exact tables only")
    p.add_argument("--json", type=Path, default=None, help="also write the rows as JSON here")
    p.add_argument("--set", action="append", default=None, metavar="snake.FIELD=VALUE",
                   help="a SnakeConfig field for both engines, as snakewarp evolve takes it "
                        "(snake.max_torque_nm=50)")
    args = p.parse_args(argv)

    def robot(snake: SnakeConfig) -> SnakeConfig:
        try:
            return snake_with_sets(snake, args.set)
        except ConfigError as e:
            p.error(str(e))

    if args.runs is not None:
        snake, names, tables = evolved_gaits(args.runs)
        snake = robot(snake)
    else:
        names = [n for n in args.gaits.split(",") if n] or list(REFERENCE_GAITS)
        unknown = [n for n in names if n not in REFERENCE_GAITS]
        if unknown:
            p.error(f"unknown gait(s) {unknown}; valid: {sorted(REFERENCE_GAITS)}")
        snake = robot(SnakeConfig())
        tables = np.stack([REFERENCE_GAITS[n](snake) for n in names])
    if args.substeps is not None:
        snake = snake.model_copy(update={"substeps": args.substeps})
    for field, value in (("rolling_resistance_m", args.rolling_resistance),
                         ("self_friction", args.self_friction),
                         ("self_static_friction", args.self_static_friction)):
        if value is not None:
            snake = SnakeConfig.model_validate(snake.model_dump() | {field: value})
    if args.copies < 1:
        p.error(f"--copies must be >= 1, got {args.copies}")
    rows, seconds = run(snake, names, tables, args.device, args.timestep, not args.no_spread,
                        MujocoSnakeOptions(noslip_iterations=args.noslip,
                                           self_friction=args.mujoco_self_friction),
                        args.copies)
    self_mu = "as the ground" if snake.self_friction is None else f"{snake.self_friction:g}"
    self_sw = self_mu + (", held at the position level" if snake.self_static_friction else "")
    self_mj = self_mu if args.mujoco_self_friction is None else f"{args.mujoco_self_friction:g}"
    print(
        f"snakewarp (device {args.device}, {snake.substeps} substeps/control step, rolling "
        f"resistance {snake.rolling_resistance_m:g} m, self friction {self_sw}) vs MuJoCo "
        f"(timestep {args.timestep * 1e3:g} ms, {args.noslip} no-slip iterations, self "
        f"friction {self_mj}); "
        f"{snake.n_steps} steps x "
        f"{snake.dt_control_s:g} s"
        + "".join(f"; {s}" for s in args.set or [])
        + (f"; means of {args.copies} copies (1 mrad noise), +- standard errors"
           if args.copies > 1 else "")
        + "; sw = snakewarp, mj = MuJoCo, ratio = sw/mj, "
        "mj drift = MuJoCo at half its timestep (speed factor, heading change)"
    )
    print(format_table(rows))
    if args.runs is not None:
        ratios = sorted(r.speed_ratio for r in rows)
        print(f"speed ratio snakewarp / MuJoCo over {len(rows)} evolved gaits: median "
              f"{ratios[len(ratios) // 2]:.2f}, range {ratios[0]:.2f}-{ratios[-1]:.2f}")
    if not args.no_poses:
        print()
        print(pose_check(snake, args.device, 0.5 * args.timestep))
    print("wall seconds: " + ", ".join(f"{k} {v:.2f}" for k, v in seconds.items()))
    if args.json is not None:
        args.json.write_text(
            json.dumps(
                {
                    "timestep_s": args.timestep,
                    "copies": args.copies,
                    "device": args.device,
                    "snake": snake.model_dump(),
                    "seconds": seconds,
                    "rows": [asdict(r) | {"passed": r.passed} for r in rows],
                },
                indent=2,
            )
        )
    return 0 if all(r.passed for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
