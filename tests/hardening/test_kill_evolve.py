"""SIGKILL ``snakewarp evolve`` at random moments, resume each time: the run ends exactly as an
uninterrupted one, and no file is ever torn."""

from __future__ import annotations

import json
import os
import time

import numpy as np
import pytest
from hardkit import (
    check_finished_run,
    check_run_files,
    comparable,
    evolve_cmds,
    kill_and_resume,
    kill_delays,
    not_a_run_yet,
    snake_grammar,
    snapshot_sources,
    temp_files,
    timed_reference,
    tiny_config,
    write_config,
)
from typer.testing import CliRunner

from cli.app import app

KILLS = 10
GENERATIONS = 60  # enough that 10 random kills land before the end


def test_ten_random_kills_of_evolve(tmp_path):
    seed = int(os.environ.get("HARDENING_KILL_SEED", time.time_ns() % 2**32))
    grammar = snake_grammar()
    code = snapshot_sources(tmp_path / "code")  # the same code for every launch
    config = write_config(tmp_path, tiny_config(max_generations=GENERATIONS,
                                                target_fitness=1e9))
    ref = tmp_path / "ref"
    bnf = code / "grammars" / "snake.bnf"
    startup_s, total_s = timed_reference(evolve_cmds(ref, config, bnf)[0], ref, code)
    out = tmp_path / "killed"
    first, again = evolve_cmds(out, config, bnf)
    log = kill_and_resume(first, again, out, KILLS, np.random.default_rng(seed),
                          kill_delays(startup_s, total_s, KILLS), grammar, fresh_if=not_a_run_yet,
                          cwd=code)
    where = f"(HARDENING_KILL_SEED={seed}, kill delays {np.round(log.delays_s, 2)})"
    assert log.kills == KILLS, f"the run finished after {log.kills} kills {where}"
    assert comparable(out) == comparable(ref), where
    check_finished_run(out, grammar)
    assert check_run_files(out, grammar) > GENERATIONS
    assert temp_files(out) <= log.temp_files_seen, "a process that was not killed left temp files"


def test_resume_removes_temp_files_of_a_killed_write(tmp_path):
    config = write_config(tmp_path, tiny_config(max_generations=1, target_fitness=1e9))
    out = tmp_path / "run"
    r = CliRunner().invoke(app, ["evolve", "--config", str(config), "--out", str(out),
                                 "--plain", "--no-replay"])
    assert r.exit_code == 0, r.output
    # what a kill in the middle of atomic_write leaves: a half-written temp file
    (out / ".checkpoint.json.k1ll3d.tmp").write_text('{"engine": {"gener')
    (out / "generations" / ".gen_0002.xml.k1ll3d.tmp").write_text("<GP nt=")
    assert json.loads((out / "checkpoint.json").read_text())["finished"]
    from snakewarp.runner import resume_run  # what `snakewarp resume` opens the run with

    run = resume_run(out)
    run.rundir.close()
    assert not temp_files(out)
