"""SIGKILL ``snakewarp evolve`` at random moments, resume each time: the run ends exactly as an
uninterrupted one, and no file is ever torn."""

from __future__ import annotations

import json
import os
import time

import numpy as np
from hardkit import (
    check_finished_run,
    check_run_files,
    comparable,
    kill_chain,
    snake_grammar,
    snapshot_sources,
    temp_files,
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
    chain = kill_chain("evolve", KILLS, GENERATIONS, tmp_path, np.random.default_rng(seed), code)
    log, ref, out = chain.log, chain.ref, chain.out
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
