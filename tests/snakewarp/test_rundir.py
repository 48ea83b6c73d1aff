import json
import multiprocessing as mp
import os
import warnings

import pytest

from snakewarp.rundir import RunDir, RunDirError, atomic_write, read_json


def test_atomic_write_replaces_whole_file(tmp_path):
    p = tmp_path / "f.json"
    atomic_write(p, "old")
    atomic_write(p, "new")
    assert p.read_text() == "new"
    assert [x.name for x in tmp_path.iterdir()] == ["f.json"]  # no temp files left


def test_failed_write_keeps_old_file(tmp_path, monkeypatch):
    p = tmp_path / "f.txt"
    atomic_write(p, "old")

    def boom(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", boom)
    with pytest.raises(OSError):
        atomic_write(p, "new")
    assert p.read_text() == "old"
    assert [x.name for x in tmp_path.iterdir()] == ["f.txt"]


def test_corrupt_json_names_file(tmp_path):
    p = tmp_path / "checkpoint.json"
    p.write_text('{"a": ')
    with pytest.raises(RunDirError, match="checkpoint.json: corrupt JSON at line 1"):
        read_json(p)


def _try_lock(path, q):
    try:
        RunDir(path).open(create=False)
        q.put("locked")
    except RunDirError as e:
        q.put(str(e))


def test_two_processes_cannot_write_one_run(tmp_path):
    rd = RunDir(tmp_path / "run").open()
    q = mp.get_context("spawn").Queue()
    p = mp.get_context("spawn").Process(target=_try_lock, args=(str(rd.path), q))
    p.start()
    p.join(60)
    assert "another process is writing this run" in q.get(timeout=5)
    rd.close()
    RunDir(rd.path).open(create=False).close()  # free again once released


def test_unwritable_directory_refused_before_work(tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    try:
        if os.access(d, os.W_OK):  # root ignores permission bits
            pytest.skip("running as a user that can write anywhere")
        with pytest.raises(RunDirError, match="cannot write here"):
            RunDir(d / "run").open()
    finally:
        d.chmod(0o700)


def test_save_generation_writes_records(tmp_path):
    rd = RunDir(tmp_path / "run").open()
    ckpt = {"history": [{"generation": 0, "best": 1.0}], "best_xml": "<GP/>", "engine": {}}
    rd.save_generation(ckpt, "<GP/>", [{"context": ["a"], "p": 1.0}])
    assert read_json(rd.file("checkpoint.json")) == ckpt
    assert json.loads(rd.file("stats.jsonl").read_text().splitlines()[0])["best"] == 1.0
    assert rd.file("generations/gen_0000.xml").read_text() == "<GP/>"
    assert rd.file("lms/gen_0000.json").exists()
    assert not rd.done
    rd.mark_done()
    assert rd.done
    rd.close()


def test_output_path_under_a_file_is_refused(tmp_path):
    f = tmp_path / "file"
    f.write_text("")
    with pytest.raises(RunDirError, match="cannot write here"):
        RunDir(f / "run").open()


def test_resume_warns_when_the_physics_code_changed(tmp_path):
    """meta.json records the physics kernel's content hash; resuming a run started by other
    physics code says so (its later generations would be scored by a different simulator)."""
    from pathlib import Path

    from snakewarp.config import EvolveConfig, merge
    from snakewarp.physics import physics_fingerprint
    from snakewarp.runner import resume_run, start_run

    grammar = (Path(__file__).resolve().parents[2] / "grammars" / "snake.bnf").read_text()
    cfg = merge(EvolveConfig(), {"gp.population_size": 6, "gp.max_generations": 1,
                                 "snake.n_steps": 5})
    start_run(tmp_path / "run", cfg, grammar).rundir.close()
    meta_path = tmp_path / "run" / "meta.json"
    meta = read_json(meta_path)
    assert meta["physics"] == physics_fingerprint() and len(meta["physics"]) == 16
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        resume_run(tmp_path / "run").rundir.close()
    meta["physics"] = "0123456789abcdef"
    meta_path.write_text(json.dumps(meta))
    with pytest.warns(RuntimeWarning, match="started with physics 0123456789abcdef"):
        resume_run(tmp_path / "run").rundir.close()
