import json
import signal
import subprocess
import time

import pytest
from PIL import Image
from typer.testing import CliRunner

from cli.app import app
from clikit import GRAMMAR, comparable, snakewarp_cmd, subprocess_env

runner = CliRunner()


def _evolve(out, config, *extra):
    return runner.invoke(app, ["evolve", "--grammar", str(GRAMMAR), "--config", str(config),
                               "--out", str(out), "--plain", *extra])


def test_evolve_writes_a_complete_run_directory(tmp_path, tiny_config):
    out = tmp_path / "run"
    r = _evolve(out, tiny_config, "--seed", "3")
    assert r.exit_code == 0, r.output
    assert "best-of-run fitness" in r.output
    for name in ("config.json", "meta.json", "grammar.bnf", "checkpoint.json", "stats.jsonl",
                 "best.xml", "done"):
        assert (out / name).exists(), name
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["seed"] == 3 and cfg["gp"]["population_size"] == 12
    meta = json.loads((out / "meta.json").read_text())
    assert meta["versions"]["warp-lang"] and meta["device"] == "cpu" and meta["seed"] == 3
    stats = [json.loads(x) for x in (out / "stats.jsonl").read_text().splitlines()]
    assert [s["generation"] for s in stats] == list(range(len(stats)))
    assert len(list((out / "generations").glob("gen_*.xml"))) == len(stats)
    assert len(list((out / "lms").glob("gen_*.json"))) == len(stats)
    # replay written at the end: images non-empty, fitness equal to the run's record
    rep = json.loads((out / "replay" / "replay.json").read_text())
    assert rep["fitness"] == rep["recorded_fitness"]
    for key in ("top", "side", "central_segment"):
        with Image.open(rep["files"][key]) as im:
            assert im.size[0] > 100 and im.getextrema() != ((255, 255), (255, 255), (255, 255))
    with Image.open(rep["files"]["gif"]) as im:
        assert im.n_frames > 1


def test_same_seed_same_run(tmp_path, tiny_config):
    a, b = tmp_path / "a", tmp_path / "b"
    assert _evolve(a, tiny_config, "--no-replay").exit_code == 0
    assert _evolve(b, tiny_config, "--no-replay").exit_code == 0
    assert comparable(a) == comparable(b)


def test_existing_run_directory_is_refused(tmp_path, tiny_config):
    out = tmp_path / "run"
    assert _evolve(out, tiny_config, "--no-replay").exit_code == 0
    r = _evolve(out, tiny_config, "--no-replay")
    assert r.exit_code == 2 and "already holds a run" in r.output


def test_invalid_config_field_is_named(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("gp:\n  population_size: -5\n")
    r = _evolve(tmp_path / "run", bad)
    assert r.exit_code == 2 and "gp.population_size" in r.output
    assert not (tmp_path / "run").exists()


def test_bad_option_values_are_named(tmp_path, tiny_config):
    r = _evolve(tmp_path / "run", tiny_config, "--scene", "moon")
    assert r.exit_code == 2 and "unknown scene 'moon'" in r.output
    r = _evolve(tmp_path / "run2", tiny_config, "--variant", "magic")
    assert r.exit_code == 2 and "variant" in r.output


def test_device_this_machine_lacks_is_named_before_anything_is_written(tmp_path, tiny_config):
    import warp as wp

    missing = f"cuda:{len(wp.get_cuda_devices())}"  # one past the last GPU Warp sees
    for device in (missing, f"{missing}+cpu"):
        r = _evolve(tmp_path / "run", tiny_config, "--device", device)
        assert r.exit_code == 2 and f"{missing} is not available on this machine" in r.output
        assert "Warp sees: cpu" in r.output and not (tmp_path / "run").exists()


def test_missing_grammar_is_named(tmp_path, tiny_config):
    r = runner.invoke(app, ["evolve", "--grammar", str(tmp_path / "nope.bnf"), "--config",
                            str(tiny_config), "--out", str(tmp_path / "run")])
    assert r.exit_code == 2 and "nope.bnf" in r.output


@pytest.mark.parametrize("extra", [(), ("--fitness-replicas", "2", "--fitness-resample")],
                         ids=["single-trial", "resampled-ensemble"])
def test_killed_run_resumes_to_the_identical_result(tmp_path, tiny_config, extra):
    ref = tmp_path / "ref"
    assert _evolve(ref, tiny_config, "--no-replay", "--generations", "6",
                   "--target", "1e9", *extra).exit_code == 0
    out = tmp_path / "killed"
    cmd = snakewarp_cmd("evolve", "--grammar", str(GRAMMAR), "--config", str(tiny_config),
                        "--out", str(out), "--plain", "--no-replay", "--generations", "6",
                        "--target", "1e9", *extra)
    proc = subprocess.Popen(cmd, env=subprocess_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.time() + 240
    while time.time() < deadline:
        stats = out / "stats.jsonl"
        if stats.exists() and len(stats.read_text().splitlines()) >= 2:
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (out / "done").exists(), "the run finished before it could be killed"
    r = runner.invoke(app, ["resume", str(out), "--plain", "--no-replay"])
    assert r.exit_code == 0, r.output
    assert (out / "done").exists()
    assert comparable(out) == comparable(ref)


def test_resume_of_finished_run_does_nothing(tmp_path, tiny_config):
    out = tmp_path / "run"
    assert _evolve(out, tiny_config, "--no-replay").exit_code == 0
    before = (out / "checkpoint.json").read_text()
    r = runner.invoke(app, ["resume", str(out), "--plain"])
    assert r.exit_code == 0 and "already finished" in r.output
    assert (out / "checkpoint.json").read_text() == before


def test_resume_of_non_run_is_refused(tmp_path):
    r = runner.invoke(app, ["resume", str(tmp_path)])
    assert r.exit_code == 2 and "not a run directory" in r.output


def test_failed_write_stops_with_a_message_and_keeps_the_checkpoint(tmp_path, tiny_config,
                                                                    monkeypatch):
    import errno

    import snakewarp.rundir as rd

    ref = tmp_path / "ref"
    assert _evolve(ref, tiny_config, "--no-replay", "--target", "1e9").exit_code == 0
    out = tmp_path / "full"
    real = rd.atomic_write
    calls = {"n": 0}

    def disk_fills_up(path, data):
        if path.name == "checkpoint.json":
            calls["n"] += 1
            if calls["n"] == 3:
                raise OSError(errno.ENOSPC, "No space left on device", str(path))
        real(path, data)

    monkeypatch.setattr(rd, "atomic_write", disk_fills_up)
    r = _evolve(out, tiny_config, "--no-replay", "--target", "1e9")
    assert r.exit_code == 2
    assert "No space left on device" in r.output and "last checkpoint is intact" in r.output
    hist = json.loads((out / "checkpoint.json").read_text())["history"]
    assert len(hist) == 2  # generations 0 and 1 saved, 2 lost with the failed write
    monkeypatch.setattr(rd, "atomic_write", real)
    r = runner.invoke(app, ["resume", str(out), "--plain", "--no-replay"])
    assert r.exit_code == 0, r.output
    assert comparable(out) == comparable(ref)
