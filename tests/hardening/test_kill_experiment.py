"""SIGKILL ``snakewarp experiment`` at random moments and continue it with ``--resume``: every run
ends as in an uninterrupted experiment, and no file is ever torn."""

from __future__ import annotations

import os
import time

import numpy as np
from hardkit import (
    check_finished_run,
    check_run_files,
    comparable,
    experiment_cmd,
    kill_and_resume,
    kill_delays,
    run_dirs,
    snake_grammar,
    snapshot_sources,
    temp_files,
    timed_reference,
    tiny_config,
    write_config,
)

KILLS = 6
GENERATIONS = 30


def test_random_kills_of_an_experiment(tmp_path):
    seed = int(os.environ.get("HARDENING_KILL_SEED", time.time_ns() % 2**32))
    grammar = snake_grammar()
    code = snapshot_sources(tmp_path / "code")  # the same code for every launch
    config = write_config(tmp_path, tiny_config(max_generations=GENERATIONS,
                                                target_fitness=1e9))
    ref = tmp_path / "ref"
    bnf = code / "grammars" / "snake.bnf"
    startup_s, total_s = timed_reference(experiment_cmd(ref, config, grammar=bnf), ref, code)
    out = tmp_path / "killed"
    cmd = experiment_cmd(out, config, grammar=bnf)
    log = kill_and_resume(cmd, cmd, out, KILLS, np.random.default_rng(seed),
                          kill_delays(startup_s, total_s, KILLS), grammar, cwd=code)
    where = f"(HARDENING_KILL_SEED={seed}, kill delays {np.round(log.delays_s, 2)})"
    assert log.kills == KILLS, f"the experiment finished after {log.kills} kills {where}"
    runs = run_dirs(out)
    assert [p.name for p in runs] == ["canonical-0", "lms-0"]
    for run in runs:
        assert comparable(run) == comparable(ref / "runs" / run.name), f"{run.name} {where}"
        check_finished_run(run, grammar)
    assert check_run_files(out, grammar) > 2 * GENERATIONS
    assert temp_files(out) <= log.temp_files_seen, "a process that was not killed left temp files"
