"""Generality of adapted gaits (paper Figs. 11-13): gaits evolved before and after adaptation to
the challenging environment, evaluated in unanticipated scenes (a pile of boxes, a pen of walls
one diameter high)."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

import lpcsg
from snakewarp.config import merge, run_config, scene_overrides
from snakewarp.evaluate import SnakeEvaluator
from snakewarp.experiment import best_of_runs
from snakewarp.replay import Genotype, replay
from snakewarp.rundir import RunDirError, atomic_write, read_json, write_json

#: The unanticipated scenes of Figs. 11 (pile of boxes) and 13 (pen of walls).
GENERALITY_SCENES = ("pile", "pen")


def evaluate_generality(adapted_dir: str | Path, out_dir: str | Path,
                        scenes: tuple[str, ...] = GENERALITY_SCENES, images: bool = True) -> dict:
    """Evaluate the gaits an adaptation experiment started from ("before") and its best-of-run
    gaits ("after") in ``scenes``; writes generality.json, generality.csv, report.md, replays.
    """
    adapted_dir, out = Path(adapted_dir), Path(out_dir)
    try:
        seeds = read_json(adapted_dir / "seeds.json")
        run_cfg_path = next(iter(sorted(adapted_dir.glob("runs/*/config.json"))))
    except (FileNotFoundError, StopIteration):
        raise RunDirError(f"{adapted_dir}: not an adaptation experiment (no seeds.json or runs)")
    if not seeds:
        raise RunDirError(f"{adapted_dir}: the experiment was not seeded with earlier gaits")
    cfg = run_config(run_cfg_path)
    grammar = lpcsg.Grammar.from_file(run_cfg_path.parent / "grammar.bnf")
    sets = {"before": seeds, "after": [xml for _, xml in best_of_runs(adapted_dir)]}
    out.mkdir(parents=True, exist_ok=True)
    result: dict = {"adapted": str(adapted_dir), "scenes": {}}
    for scene in scenes:
        scfg = merge(cfg, scene_overrides(scene))
        ev = SnakeEvaluator.from_config(scfg)
        result["scenes"][scene] = {}
        for name, xmls in sets.items():
            trees = [lpcsg.from_xml(x, grammar) for x in xmls]
            fit = ev([lpcsg.phenotype(t) for t in trees])
            best = int(np.argmax(fit))
            result["scenes"][scene][name] = {"n": len(fit), "mean": float(fit.mean()),
                                             "max": float(fit.max()), "best_index": best}
            if images:
                replay(Genotype(trees[best], scfg, None, adapted_dir), out / f"{scene}-{name}",
                       gif=False)
    write_json(out / "generality.json", result)
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["scene", "gaits", "n", "mean_fitness", "max_fitness"])
    lines = ["# Generality of adapted gaits (paper Figs. 11-13)", "",
             f"Gaits before adaptation (the {len(sets['before'])} that seeded {adapted_dir}) and "
             f"after (its best-of-run gaits), evaluated in scenes they never saw.", "",
             "| scene | gaits | n | mean fitness | best fitness |", "|---|---|---|---|---|"]
    for scene, by_set in result["scenes"].items():
        for name, r in by_set.items():
            w.writerow([scene, name, r["n"], f"{r['mean']:.4f}", f"{r['max']:.4f}"])
            lines.append(f"| {scene} | {name} | {r['n']} | {r['mean']:.2f} | {r['max']:.2f} |")
    if images:
        lines += ["", *(f"![{s} {n}]({s}-{n}/gait_top.png)" for s in scenes
                        for n in ("before", "after"))]
    atomic_write(out / "generality.csv", buf.getvalue())
    atomic_write(out / "report.md", "\n".join(lines) + "\n")
    return result
