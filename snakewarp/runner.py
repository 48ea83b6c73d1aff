"""Independent GP runs that advance together: one simulator launch per generation for all of them.

``evolve`` is one run; an experiment is many. Each run owns a :class:`RunDir`, checkpoints after
every generation and resumes from it; since the engine's state holds its random generator and the
physics is deterministic on CPU, a resumed run ends exactly where an uninterrupted one would.
"""

from __future__ import annotations

import datetime as _dt
import os
import platform
import socket
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import partial
from importlib import metadata
from pathlib import Path

import numpy as np

import lpcsg
from snakewarp.config import EvolveConfig, run_config
from snakewarp.evaluate import SnakeEvaluator
from snakewarp.physics import physics_fingerprint
from snakewarp.rundir import RunDir, RunDirError, atomic_write, read_json, write_json

#: Called after every finished generation of every run with (run, stats record).
GenerationCallback = Callable[["Run", dict], None]


def environment(cfg: EvolveConfig) -> dict:
    """What reproduces a run besides its config: versions, the physics code's fingerprint,
    device, host, time, command line."""
    versions = {}
    for pkg in ("snakewarp", "warp-lang", "numpy", "lxml", "pydantic", "typer"):
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    return {
        "seed": cfg.seed,
        "device": cfg.device,
        "versions": versions,
        "physics": physics_fingerprint(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "host": socket.gethostname(),
        "cpu_count": os.cpu_count(),
        "started": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "command": sys.argv,
    }


def evaluator_key(cfg: EvolveConfig) -> tuple:
    """Runs whose keys are equal can share one simulator launch."""
    return (cfg.snake.model_dump_json(), cfg.scene, cfg.scene_seed,
            tuple((b.min, b.max) for b in cfg.scene_boxes), cfg.fitness, cfg.damage,
            cfg.device, cfg.fitness_replicas, cfg.fitness_noise_rad, cfg.fitness_resample)


def evaluator_for(evaluators: dict[tuple, SnakeEvaluator],
                  cfg: EvolveConfig) -> SnakeEvaluator:
    """The evaluator of ``cfg``'s setting in ``evaluators`` (keyed by ``evaluator_key``),
    made and kept there on first use."""
    key = evaluator_key(cfg)
    if key not in evaluators:
        evaluators[key] = SnakeEvaluator.from_config(cfg)
    return evaluators[key]


@dataclass
class Run:
    """One GP run: its folder, engine, current state and statistics history."""

    rundir: RunDir
    cfg: EvolveConfig
    engine: lpcsg.GPEngine
    state: lpcsg.GPState
    history: list[dict] = field(default_factory=list)
    best_xml: str = ""
    best_fitness: float = float("-inf")
    finished: bool = False
    #: runs of different workers are evaluated concurrently (one host thread per worker)
    worker: int = 0

    @property
    def path(self) -> Path:
        return self.rundir.path

    @property
    def evaluations(self) -> int:
        return self.history[-1]["evaluations"] if self.history else 0


def start_run(path: str | os.PathLike, cfg: EvolveConfig, grammar_text: str,
              seed_individuals: Sequence[str] = ()) -> Run:
    """Create a run directory (refusing one that already holds a run) and its initial state.

    ``seed_individuals`` are genotype XML strings placed in the initial population (adaptation).
    """
    rundir = RunDir(path).open(create=True)
    try:
        if rundir.file("config.json").exists():
            raise RunDirError(f"{rundir.path}: already holds a run; use `snakewarp resume`")
        grammar = lpcsg.Grammar.from_text(grammar_text, source=str(rundir.file("grammar.bnf")))
        seeds = [lpcsg.from_xml(x, grammar) for x in seed_individuals]
        atomic_write(rundir.file("grammar.bnf"), grammar_text)
        write_json(rundir.file("seeds.json"), list(seed_individuals))
        write_json(rundir.file("meta.json"), environment(cfg))
        write_json(rundir.file("config.json"), cfg.model_dump(mode="json"))
    except BaseException:
        rundir.close()
        raise
    engine = lpcsg.GPEngine(grammar, cfg.gp)
    return Run(rundir, cfg, engine, engine.init(cfg.seed, seed_individuals=seeds))


def resume_run(path: str | os.PathLike) -> Run:
    """Reopen a run directory at its last checkpoint (or its start if none was written)."""
    rundir = RunDir(path).open(create=False)
    try:
        if not rundir.file("config.json").exists():
            raise RunDirError(f"{rundir.path}: no config.json, not a run directory")
        cfg = run_config(rundir.file("config.json"))
        grammar = lpcsg.Grammar.from_file(rundir.file("grammar.bnf"))
        engine = lpcsg.GPEngine(grammar, cfg.gp)
        _warn_if_physics_changed(rundir)
        ckpt = rundir.load_checkpoint()
        if ckpt is None:
            seeds = [lpcsg.from_xml(x, grammar) for x in read_json(rundir.file("seeds.json"))]
            return Run(rundir, cfg, engine, engine.init(cfg.seed, seed_individuals=seeds))
        run = Run(rundir, cfg, engine, engine.load_state(ckpt["engine"]), ckpt["history"],
                  ckpt["best_xml"], ckpt["best_fitness"], ckpt.get("finished", False))
        rundir.write_derived(ckpt)  # a kill between checkpoint and derived files is repaired here
        if run.finished and not rundir.done:
            rundir.mark_done()
        return run
    except BaseException:
        rundir.close()
        raise


def _warn_if_physics_changed(rundir: RunDir) -> None:
    """Warn when the run was started by other physics code than this process runs: the
    generations after the resume are then scored by a different simulator (meta.json)."""
    meta_path = rundir.file("meta.json")
    recorded = read_json(meta_path).get("physics") if meta_path.exists() else None
    current = physics_fingerprint()
    if recorded is not None and recorded != current:
        warnings.warn(
            f"{rundir.path}: started with physics {recorded} ({meta_path}), resumed with "
            f"physics {current}: the generations from here on are scored by different "
            "simulator code", RuntimeWarning, stacklevel=3)


def _record(run: Run, stats: lpcsg.GenerationStats, n_evaluated: int, seconds: float) -> dict:
    best_xml = lpcsg.to_xml(stats.best)
    if stats.best_fitness > run.best_fitness:
        run.best_fitness, run.best_xml = float(stats.best_fitness), best_xml
    rec = {
        "generation": int(stats.generation),
        "best": float(stats.best_fitness),
        "mean": float(stats.mean_fitness),
        "k_lms": int(stats.k_lms),
        "stagnation": int(stats.stagnation),
        "lms_size": int(stats.lms_size),
        "evaluations": run.evaluations + n_evaluated,
        "seconds": round(seconds, 4),
        "timings": {k: round(float(v), 5) for k, v in stats.timings.items()},
    }
    run.history.append(rec)
    run.finished = bool(stats.terminated)
    checkpoint = {
        "engine": run.engine.save_state(run.state),
        "history": run.history,
        "best_xml": run.best_xml,
        "best_fitness": run.best_fitness,
        "finished": run.finished,
    }
    lms = run.engine.lms_snapshot(run.state) if run.cfg.gp.variant == "lms" else None
    run.rundir.save_generation(checkpoint, best_xml, lms)
    if run.finished:
        run.rundir.mark_done()
    return rec


def _evaluate(jobs: list[tuple[int, Callable[[], np.ndarray]]]) -> list[np.ndarray]:
    """The fitness arrays of (worker, job) pairs, each job one simulator launch; the jobs of
    different workers run concurrently (one host thread per worker), those of one worker one
    after the other."""
    by_worker: dict[int, list[int]] = {}
    for i, job in enumerate(jobs):
        by_worker.setdefault(job[0], []).append(i)
    out: list[np.ndarray] = [np.zeros(0)] * len(jobs)

    def work(indices: list[int]) -> None:
        for i in indices:
            out[i] = jobs[i][1]()

    if len(by_worker) <= 1:
        for indices in by_worker.values():
            work(indices)
    else:
        with ThreadPoolExecutor(len(by_worker)) as pool:
            list(pool.map(work, by_worker.values()))  # list() re-raises a worker's exception
    return out


def advance(runs: Sequence[Run], evaluators: dict[tuple, SnakeEvaluator],
            on_generation: GenerationCallback | None = None) -> int:
    """Advance every unfinished run by one generation; returns how many advanced.

    Runs of one worker sharing an evaluator (same robot, scene, fitness, damage and device) are
    evaluated together in a single simulator launch; different workers' launches (e.g. one
    worker per GPU) run concurrently.
    """
    groups: dict[tuple, list[Run]] = {}
    for run in runs:
        if not run.finished:
            groups.setdefault((evaluator_key(run.cfg), run.worker), []).append(run)
    t0 = time.perf_counter()
    jobs, asked_by_group = [], []
    for group in groups.values():
        evaluator = evaluator_for(evaluators, group[0].cfg)
        asked = [run.engine.ask(run.state) for run in group]
        asked_by_group.append(asked)
        jobs.append((group[0].worker, partial(
            evaluator, [lpcsg.phenotype(t) for trees in asked for t in trees],
            [run.state.generation for run, trees in zip(group, asked) for _ in trees])))
    results = _evaluate(jobs)
    for group, asked, fit in zip(groups.values(), asked_by_group, results):
        offsets = np.cumsum([0] + [len(a) for a in asked])
        for i, run in enumerate(group):
            run.state, stats = run.engine.tell(run.state, fit[offsets[i]:offsets[i + 1]])
            rec = _record(run, stats, len(asked[i]), time.perf_counter() - t0)
            if on_generation is not None:
                on_generation(run, rec)
    return sum(len(g) for g in groups.values())


def run_until_done(runs: Sequence[Run], on_generation: GenerationCallback | None = None,
                   evaluators: dict | None = None) -> None:
    """Advance all runs together until each has met its termination criterion."""
    evaluators = {} if evaluators is None else evaluators
    while advance(runs, evaluators, on_generation):
        pass
