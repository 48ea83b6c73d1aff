"""Re-simulate a genotype and write what a researcher looks at: views, Figure 10, GIF, USD."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import lpcsg
from snakewarp.config import EvolveConfig, merge, run_config, scene_overrides
from snakewarp.evaluate import SnakeEvaluator
from snakewarp.fitness import displacement, heading_deg, self_contact_share
from snakewarp.physics import physics_fingerprint
from snakewarp.rundir import atomic_write, read_json


@dataclass(frozen=True)
class Genotype:
    """A genotype with the settings it was evolved under and the fitness the run recorded."""

    tree: object
    cfg: EvolveConfig
    recorded_fitness: float | None
    source: Path
    #: the physics fingerprint the run recorded (meta.json), None for a bare genotype file
    physics: str | None = None


def load_genotype(source: str | Path, grammar: str | Path = "grammars/snake.bnf",
                  cfg: EvolveConfig | None = None) -> Genotype:
    """Read a run directory (its best-of-run) or a genotype XML file (with ``grammar``)."""
    source = Path(source)
    if source.is_dir():
        run_cfg = run_config(source / "config.json")
        g = lpcsg.Grammar.from_file(source / "grammar.bnf")
        ckpt = read_json(source / "checkpoint.json") if (source / "checkpoint.json").exists() \
            else None
        if ckpt is None:
            raise FileNotFoundError(f"{source}: no finished generation to replay yet")
        meta = read_json(source / "meta.json") if (source / "meta.json").exists() else {}
        return Genotype(lpcsg.from_xml(ckpt["best_xml"], g), run_cfg, ckpt["best_fitness"],
                        source, meta.get("physics"))
    g = lpcsg.Grammar.from_file(grammar)
    try:
        text = source.read_text()
    except OSError as e:
        raise FileNotFoundError(f"{source}: cannot read genotype ({e.strerror})") from None
    return Genotype(lpcsg.from_xml(text, g), cfg or EvolveConfig(), None, source)


def replay(genotype: Genotype, out_dir: str | Path, scene: str | None = None,
           damage: int | None = None, usd: bool = False, gif: bool = True,
           overrides: dict | None = None, mujoco: bool = False) -> dict:
    """Simulate ``genotype`` (optionally in another scene, a built-in's name or a scene file,
    with damage, or with other config ``overrides`` such as ``{"snake.substeps": 40}``) and
    write the outputs. With ``mujoco`` the same table also runs in MuJoCo
    (``snakewarp.mujoco_twin``, 0.1 ms step, the ``mujoco`` extra), whose fitness is reported
    beside this engine's (and, for a run that scored perturbed replicas, their mean too).

    Returns the summary also written to ``out_dir/replay.json`` (fitness, displacement, files).
    """
    from snakewarp import render

    cfg = merge(genotype.cfg, {**scene_overrides(scene), "damage": damage, **(overrides or {})})
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ev = SnakeEvaluator.from_config(cfg)
    phen = lpcsg.phenotype(genotype.tree)
    roll = ev.rollout([phen], record="segments")
    fit = float(ev.score(roll)[0])
    # what the run scored when it evaluated perturbed replicas of each trial (their mean)
    ensemble = float(ev([phen])[0]) if cfg.fitness_replicas > 1 else None
    dist = float(displacement(roll.com, cfg.fitness)[0])
    seg, com, boxes = roll.segments[0], roll.com[0], ev.scene.boxes
    s = cfg.snake
    summary_mj = {}
    if mujoco:  # before any file is written
        from snakewarp.mujoco_twin import CHECK_TIMESTEP_S, evaluate_in_mujoco

        mj = evaluate_in_mujoco([phen], cfg, ensemble=ensemble is not None)
        summary_mj = {f"mujoco_{k}": float(v[0]) for k, v in mj.items()}
        summary_mj["mujoco_timestep_s"] = CHECK_TIMESTEP_S
    title = f"{cfg.scene}, fitness {fit:.1f} ({cfg.fitness})" + (
        f", {cfg.damage} dead joints" if cfg.damage else "")
    files = {k: str(v) for k, v in render.render_views(
        seg, com, s.radius_m, s.dt_control_s, out_dir=out, stem="gait",
        boxes=boxes if len(boxes) else None, title=title).items()}
    files["central_segment"] = str(render.render_central_segment(
        seg, com, s.dt_control_s, out_path=out / "central_segment.png", radius_m=s.radius_m,
        title=title))
    if gif:
        files["gif"] = str(render.render_gif(seg, com, s.radius_m, s.dt_control_s,
                                             out_path=out / "gait.gif",
                                             boxes=boxes if len(boxes) else None, title=title))
    if usd:
        from snakewarp.usd import write_usd

        files["usd"] = str(write_usd(seg, s.radius_m, s.dt_control_s,
                                     boxes if len(boxes) else None, out / "gait.usda"))
    same_conditions = (cfg.model_dump(exclude={"device"})
                       == genotype.cfg.model_dump(exclude={"device"}))
    summary = {
        "source": str(genotype.source), "phenotype": phen, "scene": cfg.scene,
        "damage": cfg.damage, "fitness_kind": cfg.fitness, "fitness": fit,
        "displacement_m": dist, "trial_s": s.n_steps * s.dt_control_s,
        "speed_m_s": dist / (s.n_steps * s.dt_control_s), "heading_deg": float(heading_deg(roll.com)[0]),
        "ensemble_fitness": ensemble, "fitness_replicas": cfg.fitness_replicas,
        "recorded_fitness": genotype.recorded_fitness if same_conditions else None,
        "recorded_physics": genotype.physics, "physics": physics_fingerprint(),
        # how physical the trial was: see Rollout and snakewarp/physics/README.md
        "max_penetration_m": float(roll.max_penetration_m[0]),
        "max_speed_m_s": float(roll.max_speed_m_s[0]),
        "max_torque_ratio": float(roll.max_torque_ratio[0]),
        "over_torque_share": float(roll.over_torque_share[0]),
        "self_contact_share": float(self_contact_share(roll.segments, s.radius_m)[0]),
        "files": files,
        **summary_mj,
    }
    atomic_write(out / "replay.json", json.dumps(summary, indent=1) + "\n")
    lines = [f"fitness        {fit:.4f} ({cfg.fitness}; 100 = twice the body length)",
             f"displacement   {dist:.4f} m in {summary['trial_s']:.2f} s "
             f"({summary['speed_m_s']:.3f} m/s)"]
    if ensemble is not None:
        drawn = ("as in generation 0; the run drew new ones every generation"
                 if cfg.fitness_resample else "as the run did")
        lines.append(f"ensemble       {ensemble:.4f} (mean of {cfg.fitness_replicas} trials, all "
                     f"but this one perturbed by {cfg.fitness_noise_rad:g} rad, {drawn})")
    if summary["recorded_fitness"] is not None:
        other = genotype.physics not in (None, summary["physics"])
        lines.append(f"recorded       {summary['recorded_fitness']:.4f} (by the run"
                     + (f", with other physics code: {genotype.physics}, this is "
                        f"{summary['physics']})" if other else ")"))
    if mujoco:
        ratio = fit / summary["mujoco_fitness"] if summary["mujoco_fitness"] > 0 else float("inf")
        turn = (summary["mujoco_heading_deg"] - summary["heading_deg"] + 180.0) % 360.0 - 180.0
        lines.append(f"mujoco         {summary['mujoco_fitness']:.4f} (the same table in MuJoCo "
                     f"at {1e3 * summary['mujoco_timestep_s']:g} ms: this engine's fitness is "
                     f"{ratio:.2f}x "
                     f"its; heading {turn:+.0f} deg from this one's)")
        if ensemble is not None:
            mj_ens = summary["mujoco_ensemble_fitness"]
            lines.append(f"mujoco ens.    {mj_ens:.4f} (the same {cfg.fitness_replicas} trials in "
                         f"MuJoCo: this engine's ensemble is "
                         f"{ensemble / mj_ens if mj_ens > 0 else float('inf'):.2f}x its)")
    lines.append(f"servo torque   worst {summary['max_torque_ratio']:.2f}x its limit in a substep, "
                 f"{100 * summary['over_torque_share']:.2f} % of servo-substeps over 1.05x")
    lines.append(f"plausibility   fastest sphere {summary['max_speed_m_s']:.2f} m/s, deepest "
                 f"overlap {1000 * summary['max_penetration_m']:.1f} mm")
    touch = summary["self_contact_share"]
    lines.append(f"self contacts  at {100 * touch:.0f} % of the control steps" + (
        " (a fitness that rests on them may be the step's: check it with --set "
        "snake.substeps=320)" if touch > 0 else ""))
    atomic_write(out / "fitness.txt", "\n".join(lines) + "\n")
    return summary


def replay_run(source: str | Path, out: str | Path | None = None, **kw) -> Path:
    """Replay a run directory's best-of-run into ``source/replay`` (or ``out``); returns it."""
    g = load_genotype(source)
    target = Path(out) if out else Path(source) / "replay"
    replay(g, target, **kw)
    return target

