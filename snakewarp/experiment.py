"""The paper's Section 4 experiments as presets: R independent runs of each variant, advanced
together so that each generation costs one simulator launch per condition.

Directory layout (read by :mod:`snakewarp.report`)::

    EXP_DIR/experiment.json                    preset, overrides, conditions
    EXP_DIR/runs/<variant>-<k>/...             a run directory (see snakewarp.rundir)
    EXP_DIR/<condition>/experiment.json        when a preset has several conditions (damage)
    EXP_DIR/<condition>/runs/<variant>-<k>/...

Run ``k`` of every variant starts from the same seed, so the variants are compared on the same
initial populations (common random numbers).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import lpcsg
from snakewarp.config import EvolveConfig, merge
from snakewarp.rundir import RunDirError, read_json, write_json
from snakewarp.runner import GenerationCallback, Run, resume_run, run_until_done, start_run

VARIANTS = ("lms", "canonical")
#: Adaptation experiments start from this many best-of-run genotypes (paper Section 4.2).
N_SEEDED = 20


@dataclass(frozen=True)
class Preset:
    """One experiment of the paper: base settings and, optionally, several conditions."""

    name: str
    figure: str
    description: str
    settings: dict = field(default_factory=dict)
    #: condition name -> extra settings (dotted paths), e.g. damage levels
    conditions: dict = field(default_factory=dict)
    #: adaptation: seeded from best-of-run genotypes of an earlier experiment (--from)
    adapts: bool = False


PRESETS: dict[str, Preset] = {p.name: p for p in (
    Preset("fig5-any", "5", "evolution, fitness = velocity in any direction",
           {"fitness": "any", "scene": "flat"}),
    Preset("fig6-forward", "6", "evolution, fitness = velocity forward only",
           {"fitness": "forward", "scene": "flat"}),
    Preset("fig7-tunnel", "7", "evolution in a narrow tunnel, fitness along the tunnel",
           {"fitness": "tunnel", "scene": "tunnel"}),
    Preset("fig8-challenging", "8", "adaptation of sidewinding to the challenging environment",
           {"fitness": "any", "scene": "challenging"}, adapts=True),
    Preset("fig14-damage", "14", "adaptation of sidewinding to damage of 1, 2, 4 and 8 segments",
           {"fitness": "any", "scene": "flat"},
           conditions={f"damage-{n}": {"damage": n} for n in (1, 2, 4, 8)}, adapts=True),
)}


def preset(name: str) -> Preset:
    """The preset called ``name``; ValueError listing the valid names otherwise."""
    if name not in PRESETS:
        raise ValueError(f"unknown experiment {name!r}; valid: {', '.join(PRESETS)}")
    return PRESETS[name]


def best_of_runs(exp_dir: str | Path, n: int = N_SEEDED) -> list[tuple[float, str]]:
    """The ``n`` fittest best-of-run genotypes (fitness, XML) of all runs under ``exp_dir``."""
    found = []
    for ckpt_path in sorted(Path(exp_dir).glob("**/runs/*/checkpoint.json")):
        ckpt = read_json(ckpt_path)
        if ckpt.get("best_xml"):
            found.append((float(ckpt["best_fitness"]), ckpt["best_xml"]))
    if not found:
        raise RunDirError(f"{exp_dir}: no finished runs to take best-of-run genotypes from")
    found.sort(key=lambda fx: -fx[0])
    return found[:n]


def _healthy_best(cfg: EvolveConfig, seeds: Sequence[str], grammar_text: str) -> float:
    """Fh: best fitness of the seeded genotypes on the healthy snake in the same scene."""
    from snakewarp.evaluate import SnakeEvaluator

    grammar = lpcsg.Grammar.from_text(grammar_text)
    phenotypes = [lpcsg.phenotype(lpcsg.from_xml(xml, grammar)) for xml in seeds]
    ev = SnakeEvaluator.from_config(merge(cfg, {"damage": 0}))
    return float(ev(phenotypes).max())


@dataclass(frozen=True)
class RunSpec:
    """Everything needed to create or reopen one run of an experiment (picklable, for workers)."""

    path: str
    cfg: EvolveConfig
    grammar_text: str
    seeds: tuple[str, ...] = ()
    worker: int = 0

    def open(self) -> Run:
        """Resume the run if its directory holds one, else start it."""
        if (Path(self.path) / "config.json").exists():
            run = resume_run(self.path)
        else:
            run = start_run(self.path, self.cfg, self.grammar_text, self.seeds)
        run.worker = self.worker
        return run


def spread(specs: Sequence[RunSpec], devices: Sequence[str]) -> list[RunSpec]:
    """Deal the runs round-robin over ``devices`` (e.g. ``cuda:0, cuda:1``; ``cpu`` may repeat),
    one worker per entry. A run keeps the device it was started on when resumed; results do not
    depend on the device count because each run is evaluated independently of the others."""
    return [replace(s, cfg=merge(s.cfg, {"device": devices[i % len(devices)]}),
                    worker=i % len(devices)) for i, s in enumerate(specs)]


def plan_experiment(name: str, exp_dir: str | Path, grammar_text: str, runs: int = 10,
                    base: EvolveConfig | None = None, overrides: dict | None = None,
                    from_dir: str | Path | None = None, resume: bool = False,
                    variants: Sequence[str] = VARIANTS) -> list[RunSpec]:
    """Write the experiment's description files and list its runs (nothing is simulated yet).

    With ``resume`` an existing experiment directory is continued: finished runs come back
    finished and cost nothing, unfinished ones continue from their checkpoints.
    """
    p = preset(name)
    exp_dir = Path(exp_dir)
    meta_path = exp_dir / "experiment.json"
    if meta_path.exists() and not resume:
        raise RunDirError(f"{exp_dir}: holds an experiment already; pass --resume to continue it")
    if p.adapts and from_dir is None and not meta_path.exists():
        raise ValueError(f"experiment {name} adapts earlier gaits: give --from EXPERIMENT_DIR "
                         "(e.g. a finished fig5-any)")
    # a preset names its scene: the boxes of a custom scene in ``base`` do not carry over
    cfg = merge(base or EvolveConfig(), {**p.settings, "scene_boxes": [], **(overrides or {})})
    seeds_path = exp_dir / "seeds.json"
    if seeds_path.exists():
        seeds = read_json(seeds_path)
    else:
        seeds = [xml for _, xml in best_of_runs(from_dir)] if p.adapts else []
        exp_dir.mkdir(parents=True, exist_ok=True)
        write_json(seeds_path, seeds)
    specs: list[RunSpec] = []
    for cond, extra in (p.conditions or {"": {}}).items():
        cdir = exp_dir / cond if cond else exp_dir
        ccfg = merge(cfg, extra)
        if not (cdir / "experiment.json").exists():
            info = {
                "name": name, "figure": p.figure, "description": p.description,
                "condition": cond or None, "variants": list(variants), "runs": runs,
                "target_fitness": ccfg.gp.target_fitness,
                "population_size": ccfg.gp.population_size,
                "max_generations": ccfg.gp.max_generations, "scene": ccfg.scene,
                "fitness": ccfg.fitness, "damage": ccfg.damage,
                "from": str(from_dir) if from_dir else None, "seeded": len(seeds),
                "config": ccfg.model_dump(mode="json"),
            }
            if ccfg.damage and seeds:
                info["healthy_best_fitness"] = _healthy_best(ccfg, seeds, grammar_text)
            cdir.mkdir(parents=True, exist_ok=True)
            write_json(cdir / "experiment.json", info)
        for variant in variants:
            for k in range(runs):
                rcfg = merge(ccfg, {"gp.variant": variant, "seed": ccfg.seed + k})
                specs.append(RunSpec(str(cdir / "runs" / f"{variant}-{k}"), rcfg, grammar_text,
                                     tuple(seeds)))
    if p.conditions and not meta_path.exists():
        write_json(meta_path, {"name": name, "figure": p.figure, "description": p.description,
                               "conditions": list(p.conditions), "runs": runs,
                               "variants": list(variants)})
    return specs


def host_processes(specs: Sequence[RunSpec]) -> int:
    """Host processes ``run_local`` spreads ``specs``' runs over by default: on a GPU one per
    run up to the cores but one (the simulator's driver thread); on the CPU none (1: all in this
    process), since the simulator needs every core there."""
    if len(specs) < 2 or not any("cuda" in s.cfg.device for s in specs):
        return 1
    return max(1, min(len(specs), (os.cpu_count() or 1) - 1))


def run_local(specs: Sequence[RunSpec], on_generation: GenerationCallback | None = None,
              processes: int | None = None) -> None:
    """Advance every run together to its end, each generation of all of them in one launch per
    setting. ``processes`` (default ``host_processes``): above 1, the runs' host work (variation,
    LMS, angle tables, checkpoints) is spread over that many processes
    (``snakewarp.host_processes``; callbacks then get a ``RunRef``), with the same results."""
    processes = host_processes(specs) if processes is None else processes
    if processes > 1:
        from snakewarp.host_processes import run_in_processes

        run_in_processes(specs, processes, on_generation)
        return
    runs: list[Run] = []
    try:
        for spec in specs:
            runs.append(spec.open())
        run_until_done(runs, on_generation)
    finally:
        for r in runs:
            r.rundir.close()
