"""SIGKILL ``snakewarp experiment`` at random moments and continue it with ``--resume``: every run
ends as in an uninterrupted experiment, and no file is ever torn."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest
from hardkit import (
    check_finished_run,
    check_run_files,
    comparable,
    kill_chain,
    run_dirs,
    snake_grammar,
    snapshot_sources,
    temp_files,
)

KILLS = 6
GENERATIONS = 30


@pytest.mark.parametrize("processes", [1, 2])
def test_random_kills_of_an_experiment(tmp_path, processes):
    """With 2 host processes, the kill hits this process while they may be writing checkpoints
    (after sending the next generation's tables); the reference ran in one process."""
    seed = int(os.environ.get("HARDENING_KILL_SEED", time.time_ns() % 2**32))
    grammar = snake_grammar()
    code = snapshot_sources(tmp_path / "code")  # the same code for every launch
    chain = kill_chain("experiment", KILLS, GENERATIONS, tmp_path, np.random.default_rng(seed),
                       code, processes)
    log, ref, out = chain.log, chain.ref, chain.out
    where = f"(HARDENING_KILL_SEED={seed}, kill delays {np.round(log.delays_s, 2)})"
    assert log.kills == KILLS, f"the experiment finished after {log.kills} kills {where}"
    runs = run_dirs(out)
    assert [p.name for p in runs] == ["canonical-0", "lms-0"]
    for run in runs:
        assert comparable(run) == comparable(ref / "runs" / run.name), f"{run.name} {where}"
        check_finished_run(run, grammar)
    assert check_run_files(out, grammar) > 2 * GENERATIONS
    assert temp_files(out) <= log.temp_files_seen, "a process that was not killed left temp files"
