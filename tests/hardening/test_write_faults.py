"""Injected write failures (disk full, permission denied) on each kind of record: the run stops
with a message naming the file, keeps its last checkpoint, and resumes to the identical result."""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import pytest
from hardkit import (
    ERRNOS,
    GRAMMAR,
    WRITE_TARGETS,
    check_run_files,
    comparable,
    failing_atomic_write,
    snake_grammar,
    temp_files,
    tiny_config,
    write_config,
)
from typer.testing import CliRunner

import snakewarp.rundir as rd
from cli.app import app

runner = CliRunner()
REAL_ATOMIC_WRITE = rd.atomic_write
TARGETS = ["stats.jsonl", "generations/*.xml", "lms/*.json", "best.xml"]


def _evolve(out: Path, config: Path):
    return runner.invoke(app, ["evolve", "--grammar", str(GRAMMAR), "--config", str(config),
                               "--out", str(out), "--plain", "--no-replay"])


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ref")
    config = write_config(tmp, tiny_config(max_generations=4, target_fitness=1e9))
    r = _evolve(tmp / "ref", config)
    assert r.exit_code == 0, r.output
    return tmp / "ref", config


@pytest.mark.parametrize("err", list(ERRNOS))
@pytest.mark.parametrize("target", TARGETS)
def test_failed_record_write_stops_and_resumes_identically(reference, tmp_path, monkeypatch,
                                                          target, err):
    ref, config = reference
    out = tmp_path / "run"
    real = REAL_ATOMIC_WRITE
    failing = failing_atomic_write(real, WRITE_TARGETS[target], ERRNOS[err], on_call=3)
    monkeypatch.setattr(rd, "atomic_write", failing)
    r = _evolve(out, config)
    assert failing.calls["n"] >= 3, "the injected failure was never reached"
    assert r.exit_code == 2, r.output
    assert os.strerror(ERRNOS[err]) in r.output and "last checkpoint is intact" in r.output
    assert "Traceback" not in r.output
    assert "snakewarp resume" in r.output
    # the checkpoint is whole and is a prefix of the uninterrupted run
    hist = comparable(out)["history"]
    assert 2 <= len(hist) <= 3 and hist == comparable(ref)["history"][:len(hist)]
    check_run_files(out, snake_grammar())
    assert not temp_files(out)
    monkeypatch.setattr(rd, "atomic_write", real)
    r = runner.invoke(app, ["resume", str(out), "--plain", "--no-replay"])
    assert r.exit_code == 0, r.output
    assert comparable(out) == comparable(ref)
    stats = [json.loads(x) for x in (out / "stats.jsonl").read_text().splitlines()]
    assert [s["generation"] for s in stats] == list(range(5))


def _fail_fsync_of(name: str, err: int, monkeypatch) -> None:
    """A real-looking failure: ``os.fsync`` of the temp file for ``name`` raises OSError(err)
    without a file name, as the kernel reports a full disk on write/fsync."""
    real = os.fsync

    def fsync(fd):
        if f".{name}." in os.readlink(f"/proc/self/fd/{fd}"):
            raise OSError(err, os.strerror(err))
        real(fd)

    monkeypatch.setattr(rd.os, "fsync", fsync)


def test_disk_full_on_fsync_keeps_the_checkpoint(reference, tmp_path, monkeypatch):
    ref, config = reference
    out = tmp_path / "run"
    _fail_fsync_of("stats.jsonl", errno.ENOSPC, monkeypatch)
    r = _evolve(out, config)
    assert r.exit_code == 2 and "No space left on device" in r.output
    assert "Traceback" not in r.output
    assert not temp_files(out)  # the temp file was removed after the failed fsync
    monkeypatch.undo()
    assert runner.invoke(app, ["resume", str(out), "--plain", "--no-replay"]).exit_code == 0
    assert comparable(out) == comparable(ref)


def test_disk_full_message_names_the_file(reference, tmp_path, monkeypatch):
    _, config = reference
    _fail_fsync_of("checkpoint.json", errno.ENOSPC, monkeypatch)
    r = _evolve(tmp_path / "run", config)
    assert r.exit_code == 2 and "checkpoint.json" in r.output


@pytest.mark.parametrize("name", ["seeds.json", "meta.json", "config.json"])
def test_failed_write_while_starting_evolve_is_a_message(tmp_path, monkeypatch, name):
    config = write_config(tmp_path, tiny_config())
    failing = failing_atomic_write(REAL_ATOMIC_WRITE, lambda p: p.name == name, errno.ENOSPC, 1)
    monkeypatch.setattr(rd, "atomic_write", failing)
    r = _evolve(tmp_path / "run", config)
    assert r.exit_code == 2 and "No space left on device" in r.output


def test_failed_write_while_resuming_is_a_message(reference, tmp_path, monkeypatch):
    _, config = reference
    out = tmp_path / "run"
    failing = failing_atomic_write(REAL_ATOMIC_WRITE, WRITE_TARGETS["checkpoint.json"],
                                   errno.ENOSPC, 3)
    monkeypatch.setattr(rd, "atomic_write", failing)
    assert _evolve(out, config).exit_code == 2
    failing = failing_atomic_write(REAL_ATOMIC_WRITE, WRITE_TARGETS["stats.jsonl"],
                                   errno.ENOSPC, 1)
    monkeypatch.setattr(rd, "atomic_write", failing)
    r = runner.invoke(app, ["resume", str(out), "--plain", "--no-replay"])
    assert r.exit_code == 2 and "No space left on device" in r.output


@pytest.mark.parametrize("name", ["seeds.json", "experiment.json"])
def test_failed_write_while_planning_an_experiment_is_a_message(tmp_path, monkeypatch, name):
    config = write_config(tmp_path, tiny_config())
    failing = failing_atomic_write(REAL_ATOMIC_WRITE, lambda p: p.name == name, errno.ENOSPC, 1)
    monkeypatch.setattr(rd, "atomic_write", failing)
    r = runner.invoke(app, ["experiment", "fig5-any", "--grammar", str(GRAMMAR), "--config",
                            str(config), "--out", str(tmp_path / "exp"), "--runs", "1",
                            "--plain", "--no-report"])
    assert r.exit_code == 2 and "No space left on device" in r.output


def _unwritable_place() -> Path:
    """A path whose parent refuses new entries even for root (sysfs)."""
    p = Path("/sys/snakewarp-hardening/out")
    try:
        p.parent.mkdir()
    except OSError:
        return p
    p.parent.rmdir()
    pytest.skip("/sys accepts new folders here")


def test_unwritable_evolve_output_is_refused_before_any_work(tmp_path):
    config = write_config(tmp_path, tiny_config())
    r = _evolve(_unwritable_place(), config)
    assert r.exit_code == 2 and "cannot write here" in r.output
    assert "run directory" not in r.output  # refused before the run began


def test_unwritable_experiment_output_is_refused_before_any_work(tmp_path):
    config = write_config(tmp_path, tiny_config())
    r = runner.invoke(app, ["experiment", "fig5-any", "--grammar", str(GRAMMAR), "--config",
                            str(config), "--out", str(_unwritable_place()), "--runs", "1",
                            "--plain", "--no-report"])
    assert r.exit_code == 2 and "cannot write" in r.output
