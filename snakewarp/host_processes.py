"""Runs spread over host processes, simulated by this one: one launch per generation for all.

With a GPU the simulator is no longer what a generation of many runs waits for: it is the host's
work between launches (each run's variation, LMS update, angle tables and checkpoint), done one
run after another in one Python process (Fig. 5 on an H200: about 2.6 s of every 3.6 s a
generation). Here each host process owns some runs and does that work for them at the same time
as the others; this process gathers their angle tables, simulates all runs sharing a setting in
one launch (``runner._evaluate``), and hands the fitness back. Results are identical to
``run_until_done`` in one process (tests check), and checkpoints are written as there: a run
killed at any moment resumes from its last one.
"""

from __future__ import annotations

import multiprocessing as mp
import subprocess
import sys
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from multiprocessing.connection import Connection
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

import lpcsg
from snakewarp.config import EvolveConfig
from snakewarp.evaluate import SnakeEvaluator
from snakewarp.runner import GenerationCallback, _evaluate, _record, evaluator_for, evaluator_key

if TYPE_CHECKING:
    from snakewarp.experiment import RunSpec


@dataclass(frozen=True)
class RunRef:
    """What this process knows of a run that a host process owns (given to callbacks in place
    of the ``Run``)."""

    path: Path
    cfg: EvolveConfig
    worker: int


def _serve(conn: Connection, specs: Sequence[RunSpec]) -> None:
    """A host process: open ``specs``' runs, then answer "ask" (angle tables of every unfinished
    run's new individuals), "tell" (their fitness: select, vary, checkpoint) until "close"."""
    runs = []
    try:
        runs = [s.open() for s in specs]
        evaluators: dict[tuple, SnakeEvaluator] = {}
        asked: dict[int, int] = {}
        conn.send(("ready", [r.finished for r in runs]))
        while (msg := conn.recv())[0] != "close":
            if msg[0] == "ask":
                out = []
                for i, run in enumerate(runs):
                    if run.finished:
                        continue
                    ev = evaluator_for(evaluators, run.cfg)
                    phenotypes = [lpcsg.phenotype(t) for t in run.engine.ask(run.state)]
                    asked[i] = len(phenotypes)
                    out.append((i, ev.trials(phenotypes, [run.state.generation] * len(phenotypes))))
                conn.send(("asked", out))
            else:  # ("tell", {run index: fitness}, seconds)
                recs = []
                for i, fit in msg[1].items():
                    run = runs[i]
                    run.state, stats = run.engine.tell(run.state, fit)
                    recs.append((i, _record(run, stats, asked.pop(i), msg[2]), run.finished))
                conn.send(("told", recs))
    except BaseException as e:  # noqa: BLE001 (sent to the parent, which re-raises it)
        try:
            conn.send(("error", e, traceback.format_exc()))
        except Exception:  # noqa: BLE001 (an exception that cannot be sent)
            conn.send(("error", RuntimeError(str(e)), traceback.format_exc()))
    finally:
        for r in runs:
            r.rundir.close()


def _receive(conn: Connection, kind: str):
    """The payload of the next message, which must be ``kind``; a host process's exception is
    re-raised here, with its traceback as a note."""
    try:
        msg = conn.recv()
    except EOFError:
        raise RuntimeError("a host process of the experiment died (its error, if any, is "
                           "above); continue with --resume") from None
    if msg[0] == "error":
        if hasattr(msg[1], "add_note"):  # Python 3.11+
            msg[1].add_note(f"in a host process:\n{msg[2]}")
        raise msg[1]
    assert msg[0] == kind, msg[0]
    return msg[1]


def _child(fd: int) -> None:
    """Entry point of a host process: serve the parent on the socket ``fd``."""
    conn = Connection(fd)
    _serve(conn, conn.recv())


def _start(specs: list[RunSpec]) -> tuple[subprocess.Popen, Connection]:
    """A host process for ``specs`` (a fresh interpreter: this process may hold a CUDA context,
    and its main module need not be importable), and the connection to it."""
    parent, child = mp.Pipe()
    code = (f"import sys; sys.path[:0] = {sys.path!r}; "
            f"from snakewarp.host_processes import _child; _child({child.fileno()})")
    proc = subprocess.Popen([sys.executable, "-c", code], pass_fds=[child.fileno()])
    child.close()
    parent.send(specs)
    return proc, parent


def run_in_processes(specs: Sequence[RunSpec], processes: int,
                     on_generation: GenerationCallback | None = None) -> None:
    """Advance ``specs``' runs to their ends with their host work spread over ``processes``
    processes (runs dealt round-robin) and their simulation done here."""
    chunks = [list(specs[k::processes]) for k in range(min(processes, len(specs)))]
    conns, procs = [], []
    try:
        for chunk in chunks:
            proc, conn = _start(chunk)
            procs.append(proc)
            conns.append(conn)
        refs = [[RunRef(Path(s.path), s.cfg, s.worker) for s in chunk] for chunk in chunks]
        finished = [_receive(c, "ready") for c in conns]
        evaluators: dict[tuple, SnakeEvaluator] = {}
        while True:
            t0 = time.perf_counter()
            active = [k for k, fin in enumerate(finished) if not all(fin)]
            if not active:
                return
            for k in active:
                conns[k].send(("ask",))
            # the runs that share a setting and a worker (device) are simulated together
            groups: dict[tuple, list] = {}
            for k in active:
                for i, trials in _receive(conns[k], "asked"):
                    ref = refs[k][i]
                    groups.setdefault((evaluator_key(ref.cfg), ref.worker), []).append(
                        (k, i, trials))
            jobs, replicas = [], []
            for members in groups.values():
                ref = refs[members[0][0]][members[0][1]]
                ev = evaluator_for(evaluators, ref.cfg)
                jobs.append((ref.worker, partial(ev.fitness_of_trials,
                                                 np.concatenate([m[2] for m in members]))))
                replicas.append(ev.replicas)
            fits: dict[int, dict[int, np.ndarray]] = {k: {} for k in active}
            for members, per_trial, fit in zip(groups.values(), replicas, _evaluate(jobs)):
                at = 0
                for k, i, trials in members:
                    n = len(trials) // per_trial
                    fits[k][i] = fit[at:at + n]
                    at += n
            seconds = time.perf_counter() - t0
            for k in active:
                conns[k].send(("tell", fits[k], seconds))
            for k in active:
                for i, rec, done in _receive(conns[k], "told"):
                    finished[k][i] = done
                    if on_generation is not None:
                        on_generation(refs[k][i], rec)
    finally:
        for c in conns:
            try:
                c.send(("close",))
            except OSError:
                pass
        for p in procs:
            try:
                p.wait(timeout=60)
            except subprocess.TimeoutExpired:
                p.kill()
