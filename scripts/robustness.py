"""Robustness figures of snakewarp: fuzzed inputs, SIGKILLs, failed writes, memory, population.

Runs the checks of ``tests/hardening`` at larger counts and writes ``docs/robustness.md``: what
was tried, how many times, what happened, on which machine and when. Rerun it anywhere::

    python scripts/robustness.py                                  # CPU, moderate counts
    python scripts/robustness.py --kills 50 --fuzz-examples 5000 --generations 1000
    python scripts/robustness.py --device cuda:0 --max-population-search --only population

A check that finds a contract broken does not stop the script: the table says so (and the bug
is then pinned by a strict xfail test in ``tests/hardening``).
"""

from __future__ import annotations

import argparse
import contextlib
import datetime as dt
import errno
import os
import platform
import sys
import tempfile
import time
import traceback
from collections import Counter, defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "hardening"))

import hardkit as hk
import numpy as np

SECTIONS = ("fuzz", "kills", "writes", "memory", "population")


class Table:
    """Rows of the report: section, what was tried, how many times, what happened."""

    def __init__(self):
        self.rows: list[tuple[str, str, str, str]] = []
        self.bugs: list[str] = []
        self.notes: list[str] = []

    def add(self, section: str, tried: str, times, happened: str, bug: bool = False) -> None:
        self.rows.append((section, tried, str(times), happened + (" **(bug)**" if bug else "")))
        print(f"[{section}] {tried}: {times} -> {happened}{' (BUG)' if bug else ''}", flush=True)
        if bug:
            self.bugs.append(f"{section}: {tried}: {happened}")


# -- fuzzing -------------------------------------------------------------------------------------

def _run_strategy(strategy, n: int, check) -> tuple[Counter, float, list[str]]:
    """Draw ``n`` examples of ``strategy``; outcome counts, slowest example (s), first failures.

    Contract violations (AssertionError) and foreign exceptions are counted, not raised, so
    that one bug does not hide the rest of the figures.
    """
    from hypothesis import HealthCheck, given, settings

    counts: Counter = Counter()
    slowest = [0.0]
    failures: list[str] = []

    @settings(max_examples=n, deadline=None, database=None, derandomize=False,
              suppress_health_check=list(HealthCheck))
    @given(strategy)
    def run(example):
        t0 = time.perf_counter()
        try:
            outcome = check(example)
        except AssertionError as e:
            outcome = "contract violated"
            if len(failures) < 3:
                failures.append(f"{example!r:.200}: {e}")
        except Exception as e:  # noqa: BLE001 - counting what escapes is the point
            outcome = f"{type(e).__name__} escaped"
            if len(failures) < 3:
                failures.append(f"{example!r:.200}: {type(e).__name__}: {e}")
        slowest[0] = max(slowest[0], time.perf_counter() - t0)
        counts[outcome if isinstance(outcome, str) else outcome[1]] += 1
        if isinstance(outcome, tuple):
            counts[f"kind:{outcome[0]}"] += 1

    run()
    return counts, slowest[0], failures


def _summary(counts: Counter, good: tuple[str, ...]) -> tuple[str, bool]:
    parts = [f"{k} {v}" for k, v in sorted(counts.items()) if not k.startswith("kind:")]
    bad = any(k not in good and not k.startswith("kind:") for k in counts)
    return ", ".join(parts), bad


def _counted(by_kind: dict, check):
    """Wrap ``check(value) -> outcome`` into a checker of ``(kind, value)`` pairs that counts each
    outcome, broken contract or escaped exception under its kind (and re-raises failures)."""
    def run(kind_value):
        kind, value = kind_value
        try:
            outcome = check(value)
        except AssertionError:
            by_kind[kind]["contract violated"] += 1
            raise
        except Exception as e:
            by_kind[kind][f"{type(e).__name__} escaped"] += 1
            raise
        by_kind[kind][outcome] += 1
        return outcome

    return run


def _timed_call(fn) -> tuple[str, float]:
    t0 = time.perf_counter()
    try:
        fn()
        outcome = "accepted"
    except Exception as e:  # noqa: BLE001
        outcome = type(e).__name__
    return outcome, time.perf_counter() - t0


def fuzz(table: Table, n: int, work: Path) -> None:
    import lpcsg
    from snakewarp import Scene, SnakeConfig, simulate
    from snakewarp.config import load_config
    from snakewarp.controller import angle_table

    g = hk.snake_grammar()
    pool = hk.tree_pool(g)

    # genotype XML, by kind of input
    by_kind: dict[str, Counter] = defaultdict(Counter)

    check_xml = _counted(by_kind, lambda doc: hk.check_genotype(doc, g))

    counts, slowest, failures = _run_strategy(hk.genotype_xml(pool), n, check_xml)
    for kind, c in sorted(by_kind.items()):
        text, bad = _summary(c, ("valid", "TreeError"))
        table.add("genotype XML", f"`from_xml`, {kind}", sum(c.values()), text, bad)
    table.notes += [f"genotype XML failure: {f}" for f in failures]
    table.add("genotype XML", "slowest fuzzed document", n, f"{slowest * 1e3:.1f} ms")

    bombs = {
        "billion laughs (10 levels x 10)": hk.billion_laughs(),
        "quadratic blow-up (50 kB entity x 30)": hk.quadratic_blowup(),
        "100,000-deep nesting (2.8 MB)": hk.deep_nesting(),
        "100,000-deep nesting, no attributes (1.1 MB)": hk.deep_nesting_compact(),
        "external entity file:///etc/passwd": hk.external_entity("file:///etc/passwd"),
        "external parameter entity file:///etc/passwd":
            hk.external_entity("file:///etc/passwd", "parameter"),
        "external entity http://127.0.0.1:9/": hk.external_entity("http://127.0.0.1:9/x"),
        "lone surrogate in a str document": '<GP nt="GP" alt="0">\ud800</GP>',
    }
    for name, doc in bombs.items():
        outcome, seconds = _timed_call(lambda doc=doc: lpcsg.from_xml(doc, g))
        table.add("genotype XML", name, 1, f"{outcome} in {seconds * 1e3:.1f} ms",
                  outcome != "TreeError" or seconds > 1.0)

    # config YAML
    by_kind = defaultdict(Counter)

    def load_text(text):
        p = work / "fuzz.yaml"
        p.write_text(text, encoding="utf-8")
        return hk.check_config(p)

    check_yaml = _counted(by_kind, load_text)

    counts, slowest, failures = _run_strategy(hk.config_document(), n, check_yaml)
    for kind, c in sorted(by_kind.items()):
        text, bad = _summary(c, ("valid", "ConfigError"))
        table.add("config YAML", f"`load_config`, {kind}", sum(c.values()), text, bad)
    table.notes += [f"config YAML failure: {f}" for f in failures]
    by_kind = defaultdict(Counter)
    check_dumped = _counted(by_kind, load_text)

    def check_mapping(doc):
        import yaml

        return check_dumped(("mapping of real fields", yaml.safe_dump(doc)))

    _run_strategy(hk.config_mapping(), n, check_mapping)
    for kind, c in sorted(by_kind.items()):
        text, bad = _summary(c, ("valid", "ConfigError"))
        table.add("config YAML", f"`load_config`, {kind}", sum(c.values()), text, bad)

    # scene files (--scene FILE.yaml)
    by_kind = defaultdict(Counter)

    def load_scene_text(text):
        p = work / "scene.yaml"
        p.write_text(text, encoding="utf-8")
        return hk.check_scene(p)

    counts, slowest, failures = _run_strategy(hk.scene_document(), n,
                                              _counted(by_kind, load_scene_text))
    for kind, c in sorted(by_kind.items()):
        text, bad = _summary(c, ("valid", "ConfigError"))
        table.add("scene file", f"`--scene FILE`, {kind}", sum(c.values()), text, bad)
    table.add("scene file", "slowest fuzzed scene file", n, f"{slowest * 1e3:.1f} ms")
    table.notes += [f"scene file failure: {f}" for f in failures]

    bomb = "".join(f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}" if i else "lol"] * 9) + "]\n"
                   for i in range(9))
    specials = {
        "alias bomb (9 levels x 9)": bomb.encode(),
        "!!python/object/apply:os.system": b"seed: !!python/object/apply:os.system ['true']\n",
        "5,000-deep flow list": ("[" * 5000 + "]" * 5000).encode(),
        "2,000-deep block mapping": "".join("  " * i + "a:\n" for i in range(2000)).encode(),
        "UTF-16 file": "seed: 1\n".encode("utf-16"),
        "Latin-1 byte": b"seed: \xe9\n",
        "5,000-digit integer": ("seed: " + "9" * 5000 + "\n").encode(),
        "empty explicit tag `seed: !!int`": b"seed: !!int\n",
        "bad timestamp `!!timestamp 2001-13-45`": b"a: !!timestamp 2001-13-45\n",
        "robot radius .inf": b"snake: {radius_m: .inf}\n",
        "target fitness .nan": b"gp: {target_fitness: .nan}\n",
        "device cuda:<Arabic-Indic 3>": 'device: "cuda:\u0663"\n'.encode(),
    }
    for name, data in specials.items():
        p = work / "special.yaml"
        p.write_bytes(data)
        outcome, seconds = _timed_call(lambda p=p: load_config(p))
        # a UTF-16 file is a valid YAML document (PyYAML decodes it); all others must be refused
        expected = ("accepted", "ConfigError") if name == "UTF-16 file" else ("ConfigError",)
        # the time limits of tests/hardening: PyYAML needs ~1 s to reach the recursion limit
        # of the deeply nested documents, so they get 5 s; every other input 1 s
        limit = 5.0 if "deep" in name else 1.0
        table.add("config YAML", name, 1, f"{outcome} in {seconds * 1e3:.1f} ms",
                  outcome not in expected or seconds > limit)

    sources = hk.project_sources()
    hits = [f"{p.relative_to(hk.ROOT)}:{h}" for p in sources for h in hk.unsafe_loader_lines(p)]
    table.add("formats", "sources scanned for pickle/marshal/shelve, unsafe YAML loaders, "
              "allow_pickle, eval/exec", len(sources),
              "none found: run records are JSON/JSONL/XML/BNF, configs use yaml.safe_load"
              if not hits else "; ".join(hits), bool(hits))

    # expressions and angle tables
    snake = SnakeConfig(n_steps=20)
    lim = snake.joint_limit_rad
    cfg = lpcsg.GPConfig()
    from hypothesis import strategies as st

    def check_generated(args):
        seed, method = args
        tree = lpcsg.generate(g, np.random.default_rng(seed), cfg.max_depth, method=method,
                              max_size=cfg.max_size)
        hk.check_angles(angle_table([lpcsg.phenotype(tree)], snake), lim)
        return "finite, within limits"

    counts, slowest, failures = _run_strategy(
        st.tuples(st.integers(0, 2**32 - 1), st.sampled_from(["full", "grow"])), n,
        check_generated)
    text, bad = _summary(counts, ("finite, within limits",))
    table.add("expressions", f"`angle_table` of grammar phenotypes at depth {cfg.max_depth} / "
              f"size {cfg.max_size}", n, text, bad)

    def check_expr(hv):
        hk.check_angles(angle_table([f"{hv[0]} ; {hv[1]}"], snake), lim)
        return "finite, within limits"

    counts, _, failures = _run_strategy(st.tuples(hk.expressions, hk.expressions), n,
                                        check_expr)
    text, bad = _summary(counts, ("finite, within limits",))
    table.add("expressions", "`angle_table` of random expressions with 1e308, 1e-308, 0",
              n, text, bad)
    table.notes += [f"expression failure: {f}" for f in failures]
    hand = hk.overflowing_phenotypes()
    outcome, _ = _timed_call(lambda: hk.check_angles(angle_table(hand, snake), lim))
    table.add("expressions", "hand-made overflows (sqr^12, x/0, 1/(t-t), inf-inf, 301-deep)",
              len(hand), "finite, within limits" if outcome == "accepted" else outcome,
              outcome != "accepted")

    tables = hk.extreme_tables(1, snake.n_steps, snake.n_joints, lim)
    pop = np.concatenate(list(tables.values()), axis=0)
    n_sims = 0
    bad_sims = []
    for scene in ("flat", "tunnel", "challenging", "pile", "pen"):
        for dead in ((), (0, 6, snake.n_joints - 1)):
            for record in ("com", "segments"):
                r = simulate(pop, snake=snake, scene=Scene.by_name(scene, snake, 0),
                             record=record, dead_joints=dead)
                n_sims += 1
                try:
                    hk.check_rollout(r)
                except AssertionError as e:
                    bad_sims.append(f"{scene} {dead} {record}: {e}")
    table.add("simulation", f"`simulate`, {len(tables)} extreme tables (bang-bang at the "
              "limits, NaN, +-inf, 1e30, float32 max) x 5 scenes x dead joints x record",
              n_sims * len(tables), "no NaN/inf in any output" if not bad_sims else
              "; ".join(bad_sims), bool(bad_sims))
    rng = np.random.default_rng(0)
    values = np.array([np.nan, np.inf, -np.inf, lim, -lim, 0.0, 1e30, 2 * lim], np.float32)
    bad_sims = []
    n_mix = max(4, n // 50)
    for i in range(n_mix):
        angles = rng.choice(values[rng.random(len(values)) < 0.6] if i % 2 else values,
                            (12, snake.n_steps, snake.n_joints, 2))
        try:
            hk.check_rollout(simulate(angles, snake=snake))
        except (AssertionError, ValueError) as e:
            bad_sims.append(str(e))
    table.add("simulation", "`simulate`, random mixtures of extreme values (12 snakes each)",
              n_mix * 12, "no NaN/inf in any output" if not bad_sims else "; ".join(bad_sims),
              bool(bad_sims))


# -- kills ---------------------------------------------------------------------------------------

def _chain(kind: str, n_kills: int, generations: int, work: Path, rng, code: Path) -> dict:
    g = hk.snake_grammar()
    chain = hk.kill_chain(kind, n_kills, generations, work, rng, code)
    log, ref, out = chain.log, chain.ref, chain.out
    identical, problems = True, []
    for run in hk.run_dirs(out):
        ref_run = ref if kind == "evolve" else ref / "runs" / run.name
        if hk.comparable(run) != hk.comparable(ref_run):
            identical = False
        try:
            hk.check_finished_run(run, g)
        except AssertionError as e:
            problems.append(f"{run.name}: {e}")
    left = hk.temp_files(out)
    return {"log": log, "identical": identical, "problems": problems, "left": left,
            "stray": left - log.temp_files_seen, "runs": len(hk.run_dirs(out)),
            "generations": generations, "startup_s": chain.startup_s, "total_s": chain.total_s}


def kills(table: Table, n: int, work: Path, seed: int) -> None:
    rng = np.random.default_rng(seed)
    work.mkdir(parents=True, exist_ok=True)
    code = hk.snapshot_sources(work / "code")  # every launch runs the same code
    plan = [("evolve", n, max(60, 6 * n)), ("experiment", max(2, n // 2), max(30, 5 * n))]
    for kind, n_kills, gens in plan:
        # chains of at most 10 kills keep each run's checkpoint history short
        chains = [min(10, n_kills - i) for i in range(0, n_kills, 10)]
        totals = Counter()
        results = []
        for k in chains:
            res = _chain(kind, k, gens // len(chains) + 20, work / f"{kind}-{len(results)}", rng,
                         code)
            results.append(res)
            log = res["log"]
            totals.update(kills=log.kills, launches=log.launches, files=log.files_checked,
                          scratch=log.restarted_from_scratch, temps=len(log.temp_files_seen))
        identical = all(r["identical"] for r in results)
        problems = [p for r in results for p in r["problems"]]
        stray = set().union(*(r["stray"] for r in results))
        stale = sum(len(r["left"]) for r in results)
        what = "`snakewarp evolve` / `resume`" if kind == "evolve" else \
            "`snakewarp experiment fig5-any --runs 1 --resume` (2 runs)"
        happened = [
            (f"{totals['launches']} launches in {len(chains)} runs of "
             f"{results[0]['generations']} generations"),
            ("final checkpoints identical to uninterrupted runs" if identical else
             "NOT identical"),
            f"{totals['files']} JSON/JSONL/XML files parsed after the kills, none torn",
            (f"temp files left by kills: {totals['temps']}, by finished processes: {len(stray)}, "
             f"still there at the end: {stale}"),
        ]
        if totals["scratch"]:
            happened.append(f"killed {totals['scratch']} time(s) before config.json existed: "
                            "evolve started again")
        if problems:
            happened.append("; ".join(problems))
        table.add("kills", f"SIGKILL of {what} at random moments, then resume", totals["kills"],
                  "; ".join(happened), not identical or bool(problems) or bool(stray)
                  or bool(stale))
        delays = [d for r in results for d in r["log"].delays_s]
        table.notes.append(
            f"{kind} kills: reference start-up {results[0]['startup_s']:.2f} s of "
            f"{results[0]['total_s']:.2f} s; kill moments {min(delays):.2f}..{max(delays):.2f} s "
            f"after launch (20% inside start-up, else within a window after the first record)")


# -- write failures -------------------------------------------------------------------------------

@contextlib.contextmanager
def _patched(obj, name, value):
    old = getattr(obj, name)
    setattr(obj, name, value)
    try:
        yield
    finally:
        setattr(obj, name, old)


def writes(table: Table, work: Path) -> None:
    from typer.testing import CliRunner

    import snakewarp.rundir as rd
    from cli.app import app

    runner = CliRunner()
    real = rd.atomic_write
    g = hk.snake_grammar()
    config = hk.write_config(work, hk.tiny_config(max_generations=4, target_fitness=1e9))

    def evolve(out):
        return runner.invoke(app, ["evolve", "--grammar", str(hk.GRAMMAR), "--config",
                                   str(config), "--out", str(out), "--plain", "--no-replay"])

    ref = work / "ref"
    assert evolve(ref).exit_code == 0
    for target, match in hk.WRITE_TARGETS.items():
        for name, err in hk.ERRNOS.items():
            out = work / f"{target.replace('/', '_').replace('*', 'x')}-{name}"
            failing = hk.failing_atomic_write(real, match, err, on_call=3)
            with _patched(rd, "atomic_write", failing):
                r = evolve(out)
            msg_ok = (r.exit_code == 2 and os.strerror(err) in r.output
                      and "last checkpoint is intact" in r.output)
            hist = hk.comparable(out)["history"]
            prefix = hist == hk.comparable(ref)["history"][:len(hist)]
            try:
                hk.check_run_files(out, g)
                whole = not hk.temp_files(out)
            except Exception:  # noqa: BLE001
                whole = False
            r2 = runner.invoke(app, ["resume", str(out), "--plain", "--no-replay"])
            same = r2.exit_code == 0 and hk.comparable(out) == hk.comparable(ref)
            table.add("write failures", f"{name} on the 3rd write of {target}", 1,
                      f"exit {r.exit_code}, message {'clear' if msg_ok else 'UNCLEAR'}; "
                      f"checkpoint whole at generation {len(hist) - 1}"
                      f"{'' if prefix and whole else ' BUT DAMAGED'}; resumed "
                      f"{'identically' if same else 'DIFFERENTLY'}",
                      not (msg_ok and prefix and whole and same))

    def starts(label, names, argv_for):
        msg = os.strerror(errno.ENOSPC)
        for name in names:
            failing = hk.failing_atomic_write(real, lambda p, n=name: p.name == n, errno.ENOSPC, 1)
            with _patched(rd, "atomic_write", failing):
                r = runner.invoke(app, argv_for(name))
            ok = r.exit_code == 2 and msg in r.output
            happened = "clear message, exit 2" if ok else (
                f"traceback, exit {r.exit_code} ({type(r.exception).__name__})")
            table.add("write failures", f"ENOSPC on {name} while {label}", 1, happened, not ok)

    starts("starting `evolve`", ["seeds.json", "meta.json", "config.json"],
           lambda n: ["evolve", "--grammar", str(hk.GRAMMAR), "--config", str(config), "--out",
                      str(work / f"start-{n}"), "--plain", "--no-replay"])
    starts("planning `experiment`", ["seeds.json", "experiment.json"],
           lambda n: ["experiment", "fig5-any", "--grammar", str(hk.GRAMMAR), "--config",
                      str(config), "--out", str(work / f"plan-{n}"), "--runs", "1", "--plain",
                      "--no-report"])
    out = work / "resume-fail"
    with _patched(rd, "atomic_write", hk.failing_atomic_write(
            real, hk.WRITE_TARGETS["checkpoint.json"], errno.ENOSPC, 3)):
        evolve(out)
    with _patched(rd, "atomic_write", hk.failing_atomic_write(
            real, hk.WRITE_TARGETS["stats.jsonl"], errno.ENOSPC, 1)):
        r = runner.invoke(app, ["resume", str(out), "--plain", "--no-replay"])
    ok = r.exit_code == 2
    table.add("write failures", "ENOSPC on stats.jsonl while `resume` reopens the run", 1,
              "clear message, exit 2" if ok else
              f"traceback, exit {r.exit_code} ({type(r.exception).__name__})", not ok)

    real_fsync = os.fsync

    def fsync(fd):
        if ".checkpoint.json." in os.readlink(f"/proc/self/fd/{fd}"):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_fsync(fd)

    with _patched(rd.os, "fsync", fsync):
        r = evolve(work / "fsync")
    named = "checkpoint.json" in r.output
    table.add("write failures", "ENOSPC from fsync (no file name, as the kernel reports it)", 1,
              f"exit {r.exit_code}, message "
              f"{'names checkpoint.json' if named else 'does not name the file'}", not named)

    unwritable = Path("/sys/snakewarp-robustness/out")
    for cmd in ("evolve", "experiment"):
        argv = ["evolve", "--config", str(config), "--out", str(unwritable), "--plain",
                "--no-replay"] if cmd == "evolve" else [
            "experiment", "fig5-any", "--config", str(config), "--out", str(unwritable),
            "--runs", "1", "--plain", "--no-report"]
        t0 = time.perf_counter()
        r = runner.invoke(app, argv)
        ok = r.exit_code == 2 and "cannot write" in r.output
        table.add("write failures", f"`{cmd} --out` under read-only /sys", 1,
                  (f"refused before any work in {time.perf_counter() - t0:.2f} s" if ok else
                   f"exit {r.exit_code} ({type(r.exception).__name__})"), not ok)


# -- memory and population -----------------------------------------------------------------------

def memory(table: Table, generations: int, work: Path, device: str) -> None:
    import lpcsg.expr
    import snakewarp.controller

    every = 50 if generations >= 200 else max(1, generations // 5)
    t0 = time.perf_counter()
    samples = hk.long_run_memory(work / "long", generations, every=every, device=device)
    seconds = time.perf_counter() - t0
    warm = [mb for gen, mb in samples if gen >= every]
    growth = max(warm) - warm[0] if warm else float("nan")
    caches = (snakewarp.controller._expressions.cache_info().currsize,
              lpcsg.expr._parse_cached.cache_info().currsize)
    trail = ", ".join(f"{gen}: {mb:.0f}" for gen, mb in samples)
    table.add("load", f"fig5-any, 1 run per variant, {generations} generations of 12 snakes "
              f"({device}, target out of reach)", generations,
              f"RSS MB by generation {trail}; growth after generation {every}: {growth:.1f} MB "
              f"in {seconds:.0f} s", not growth < 20)
    table.notes.append(
        f"long run: the bounded phenotype caches held {caches[0]} controller and {caches[1]} "
        "parsed expressions at the end (limits 8192 and 65536); the RSS growth tracks them")


def population(table: Table, device: str, steps: int, cap: int | None, start: int) -> None:
    tried = hk.population_search(device, steps=steps, start=start, max_population=cap)
    population_row(table, tried, device, steps, cap)


def population_row(table: Table, tried: list[dict], device: str, steps: int,
                   cap: int | None) -> None:
    """One table row from ``hk.population_search`` records."""
    ok = [t for t in tried if t["ok"]]
    last = tried[-1]
    trail = ", ".join(f"{t['population']}: {t['seconds']:.1f} s" if t["ok"] else
                      f"{t['population']}: {t['error']}" for t in tried)
    if last["ok"]:
        end = f"stopped at the cap {cap}"
    else:
        end = f"{last['population']} failed with {last['error']}"
    table.add("load", f"largest population of one `simulate` launch ({device}, {steps} control "
              "steps, doubling)", len(tried),
              f"largest that worked: {ok[-1]['population'] if ok else 'none'}; {end}; {trail}")


def gpu_population(table: Table, log: Path) -> None:
    """The population search of a GPU run (``bash bench/device_run.sh scale``, its log and the
    ``gpu.txt`` beside it): the records it printed, as a row of this table."""
    import ast

    tried = [ast.literal_eval(line) for line in log.read_text().splitlines()
             if line.startswith("{'population'")]
    if not tried:
        raise SystemExit(f"scripts/robustness.py: {log}: no population search records in it")
    card = log.with_name("gpu.txt")
    name = card.read_text().split(",")[0].strip() if card.exists() else "GPU"
    cmd = next((line for line in log.read_text().splitlines()
                if line.startswith("== population:")), "")
    steps = int(cmd.split("steps=")[1].split(",")[0]) if "steps=" in cmd else 0
    where = log.relative_to(ROOT) if log.is_relative_to(ROOT) else log
    population_row(table, tried, f"cuda:0, {name}, from {where}", steps, None)


# -- report --------------------------------------------------------------------------------------

def machine(device: str) -> str:
    from importlib import metadata

    try:
        warp = metadata.version("warp-lang")
    except metadata.PackageNotFoundError:
        warp = "?"
    cpu = platform.processor() or platform.machine()
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    mem = ""
    with contextlib.suppress(OSError):
        kb = int(Path("/proc/meminfo").read_text().split()[1])
        mem = f", {kb / 2**20:.0f} GiB RAM"
    return (f"{platform.node()}: {cpu}, {os.cpu_count()} cores{mem}; {platform.platform()}; "
            f"Python {platform.python_version()}, warp-lang {warp}; device {device}")


def write_report(path: Path, table: Table, args, started: dt.datetime, seconds: float) -> None:
    lines = [
        "# Robustness of snakewarp: bad input, faults and load",
        "",
        (f"Produced by `python scripts/robustness.py {' '.join(sys.argv[1:])}`".rstrip()
         + f" on {started:%Y-%m-%d %H:%M} UTC in {seconds / 60:.1f} min."),
        "",
        f"Machine: {machine(args.device)}.",
        "",
        ("Each row is one kind of input or fault, how many times it was tried and what happened. "
         "The pass criteria are those of `tests/hardening` (run by `pytest`, at smaller counts): "
         "a loader gives a valid object or its typed error naming the line, field or element, "
         "never another exception and never a hang; a killed run resumes to the identical "
         "result (checkpoint history without timings, best genotype and fitness, engine "
         "state) and no record is ever torn; a failed write stops the run with a message and "
         "the last checkpoint intact. Rows marked **(bug)** break a criterion; each is pinned by "
         "a strict `xfail` test in `tests/hardening` until fixed."),
        "",
        "| area | what was tried | times | what happened |",
        "|---|---|---:|---|",
    ]
    for section, tried, times, happened in table.rows:
        lines.append(f"| {section} | {tried} | {times} | {happened.replace('|', '/')} |")
    lines += ["", "## Notes", ""]
    lines += [f"- {n}" for n in table.notes] or ["- none"]
    lines += ["", "## Bugs found", ""]
    lines += [f"- {b}" for b in table.bugs] or ["- none"]
    lines += ["", ("The GPU row (largest population on one GPU) is the population search of "
                   "`bash bench/device_run.sh scale` on the GPU machine, read from its log with "
                   "`--gpu-log`; `python scripts/robustness.py --device cuda:0 "
                   "--max-population-search --only population` runs the same search there."), ""]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--kills", type=int, default=20, help="SIGKILLs of evolve (experiment: half)")
    ap.add_argument("--fuzz-examples", type=int, default=1000, help="examples per fuzzed input")
    ap.add_argument("--generations", type=int, default=300, help="long-run generations")
    ap.add_argument("--device", default="cpu", help="Warp device for the load checks")
    ap.add_argument("--max-population-search", action="store_true",
                    help="double the population until simulate raises; report the largest")
    ap.add_argument("--max-population", type=int, default=None,
                    help="stop the search here (default: 4096 on cpu, none on cuda)")
    ap.add_argument("--search-steps", type=int, default=20, help="control steps in the search")
    ap.add_argument("--search-start", type=int, default=64, help="first population tried")
    ap.add_argument("--only", default=",".join(SECTIONS),
                    help=f"comma-separated sections: {', '.join(SECTIONS)}")
    ap.add_argument("--gpu-log", type=Path, default=None,
                    help="add the population search of this GPU log (bench/device_run.sh scale)")
    ap.add_argument("--seed", type=int, default=None, help="seed of the kill moments")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "robustness.md")
    args = ap.parse_args(argv)
    only = {s.strip() for s in args.only.split(",")}
    unknown = only - set(SECTIONS)
    if unknown:
        ap.error(f"unknown section(s) {', '.join(sorted(unknown))}; valid: {', '.join(SECTIONS)}")
    seed = args.seed if args.seed is not None else time.time_ns() % 2**32
    started = dt.datetime.now(dt.timezone.utc)
    t0 = time.perf_counter()
    table = Table()
    table.notes.append(f"kill moments seed: {seed} (rerun with `--seed {seed}`)")
    with tempfile.TemporaryDirectory(prefix="snakewarp-robustness-") as tmp:
        work = Path(tmp)
        steps = [
            ("fuzz", lambda: fuzz(table, args.fuzz_examples, work)),
            ("kills", lambda: kills(table, args.kills, work / "kills", seed)),
            ("writes", lambda: writes(table, (work / "writes"))),
            ("memory", lambda: memory(table, args.generations, work / "memory", args.device)),
        ]
        if args.max_population_search:
            cap = args.max_population or (4096 if args.device == "cpu" else None)
            steps.append(("population", lambda: population(table, args.device,
                                                           args.search_steps, cap,
                                                           args.search_start)))
        if args.gpu_log is not None:
            steps.append(("population", lambda: gpu_population(table, args.gpu_log.resolve())))
        for name, step in steps:
            if name not in only:
                continue
            (work / name).mkdir(exist_ok=True)
            try:
                step()
            except Exception:  # noqa: BLE001 - report the section as broken, go on
                table.add(name, "the section itself", 1,
                          "crashed: " + traceback.format_exc().strip().splitlines()[-1], True)
    seconds = time.perf_counter() - t0
    write_report(args.out, table, args, started, seconds)
    print(f"wrote {args.out} ({seconds / 60:.1f} min, {len(table.bugs)} bug rows)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
