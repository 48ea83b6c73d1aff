import json

import pytest
from typer.testing import CliRunner

from cli.app import app
from clikit import GRAMMAR, comparable

runner = CliRunner()


def _experiment(name, out, config, *extra):
    return runner.invoke(app, ["experiment", name, "--grammar", str(GRAMMAR), "--config",
                               str(config), "--out", str(out), "--runs", "2", "--plain", *extra])


@pytest.fixture(scope="module")
def fig5(tmp_path_factory):
    """A tiny fig5-any experiment (2 runs x 2 variants), shared by the tests below."""
    from clikit import write_tiny_config

    tmp = tmp_path_factory.mktemp("fig5")
    cfg = write_tiny_config(tmp)
    out = tmp / "fig5"
    r = _experiment("fig5-any", out, cfg)
    assert r.exit_code == 0, r.output
    return out, cfg


def test_experiment_runs_every_variant_and_reports(fig5):
    out, _ = fig5
    runs = sorted(p.name for p in (out / "runs").iterdir())
    assert runs == ["canonical-0", "canonical-1", "lms-0", "lms-1"]
    assert all((out / "runs" / r / "done").exists() for r in runs)
    info = json.loads((out / "experiment.json").read_text())
    assert info["name"] == "fig5-any" and info["runs"] == 2
    report = (out / "report" / "report.md").read_text()
    assert "1.6" in report  # the paper's effort ratio stands beside ours
    # run k of both variants starts from the same seed
    seeds = {r: json.loads((out / "runs" / r / "config.json").read_text())["seed"] for r in runs}
    assert seeds["lms-0"] == seeds["canonical-0"] != seeds["lms-1"]


def test_batched_runs_equal_a_run_on_its_own(fig5, tmp_path):
    out, cfg = fig5
    alone = tmp_path / "alone"
    r = runner.invoke(app, ["evolve", "--grammar", str(GRAMMAR), "--config", str(cfg),
                            "--out", str(alone), "--plain", "--no-replay", "--variant", "lms",
                            "--seed", "1"])
    assert r.exit_code == 0, r.output
    assert comparable(alone) == comparable(out / "runs" / "lms-1")


def test_existing_experiment_needs_resume(fig5):
    out, cfg = fig5
    r = _experiment("fig5-any", out, cfg)
    assert r.exit_code == 2 and "--resume" in r.output
    before = {p: p.read_text() for p in out.glob("runs/*/checkpoint.json")}
    r = _experiment("fig5-any", out, cfg, "--resume", "--no-report")
    assert r.exit_code == 0, r.output
    assert {p: p.read_text() for p in out.glob("runs/*/checkpoint.json")} == before


def test_adaptation_needs_a_source(tmp_path, tiny_config):
    r = _experiment("fig14-damage", tmp_path / "d", tiny_config)
    assert r.exit_code == 2 and "--from" in r.output


def test_damage_adaptation_from_an_earlier_experiment(fig5, tmp_path):
    src, cfg = fig5
    out = tmp_path / "dmg"
    r = _experiment("fig14-damage", out, cfg, "--from", str(src), "--variants", "lms",
                    "--runs", "1")
    assert r.exit_code == 0, r.output
    top = json.loads((out / "experiment.json").read_text())
    assert top["conditions"] == ["damage-1", "damage-2", "damage-4", "damage-8"]
    d2 = json.loads((out / "damage-2" / "experiment.json").read_text())
    assert d2["damage"] == 2 and d2["healthy_best_fitness"] > 0 and d2["seeded"] == 4
    ckpt = json.loads((out / "damage-2" / "runs" / "lms-0" / "checkpoint.json").read_text())
    assert ckpt["history"][0]["generation"] == 0


def test_unknown_experiment_lists_presets(tmp_path, tiny_config):
    r = _experiment("fig99", tmp_path / "x", tiny_config)
    assert r.exit_code == 2 and "fig5-any" in r.output


def test_ray_backend_gives_the_local_results(fig5, tmp_path):
    pytest.importorskip("ray")
    import ray

    src, cfg = fig5
    out = tmp_path / "ray"
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        r = _experiment("fig5-any", out, cfg, "--backend", "ray", "--batch", "2")
    finally:
        ray.shutdown()
    assert r.exit_code == 0, r.output
    for run in ("lms-0", "lms-1", "canonical-0", "canonical-1"):
        assert comparable(out / "runs" / run) == comparable(src / "runs" / run)


def test_adaptation_and_generality(fig5, tmp_path):
    src, cfg = fig5
    fig8 = tmp_path / "fig8"
    r = _experiment("fig8-challenging", fig8, cfg, "--from", str(src), "--runs", "1")
    assert r.exit_code == 0, r.output
    gen = tmp_path / "gen"
    r = _experiment("fig11-13-generality", gen, cfg, "--from", str(fig8))
    assert r.exit_code == 0, r.output
    res = json.loads((gen / "generality.json").read_text())
    assert set(res["scenes"]) == {"pile", "pen"}
    assert res["scenes"]["pen"]["before"]["n"] == 4
    assert (gen / "pile-after" / "gait_top.png").stat().st_size > 0
    assert "| pen | after |" in (gen / "report.md").read_text()


def test_runs_dealt_over_several_workers_give_the_same_results(fig5, tmp_path):
    src, cfg = fig5
    out = tmp_path / "two-workers"
    r = _experiment("fig5-any", out, cfg, "--devices", "cpu,cpu")
    assert r.exit_code == 0, r.output
    for run in ("lms-0", "lms-1", "canonical-0", "canonical-1"):
        assert comparable(out / "runs" / run) == comparable(src / "runs" / run)


def test_runs_spread_over_host_processes_give_the_same_results(fig5, tmp_path):
    """Two host processes own the runs' GP work; this process simulates every generation."""
    src, cfg = fig5
    out = tmp_path / "two-processes"
    r = _experiment("fig5-any", out, cfg, "--processes", "2", "--no-report")
    assert r.exit_code == 0, r.output
    assert "gen" in r.output  # progress lines come back from the host processes' runs
    for run in ("lms-0", "lms-1", "canonical-0", "canonical-1"):
        assert comparable(out / "runs" / run) == comparable(src / "runs" / run)
        assert (out / "runs" / run / "done").exists()
    r = _experiment("fig5-any", out, cfg, "--processes", "0")
    assert r.exit_code == 2 and "--processes" in r.output
    # a host process's error reaches the user as it would from this process
    (out / "runs" / "lms-1" / "config.json").write_text('{"gp": {"population_size": -3}}')
    r = _experiment("fig5-any", out, cfg, "--processes", "2", "--resume", "--no-report")
    assert r.exit_code == 2 and "lms-1/config.json" in r.output, r.output


def test_bad_device_is_named(tmp_path, tiny_config):
    r = _experiment("fig5-any", tmp_path / "x", tiny_config, "--devices", "cpu,gpu7")
    assert r.exit_code == 2 and "device" in r.output


def test_set_reaches_every_run_of_an_experiment(tmp_path, tiny_config):
    r = _experiment("fig5-any", tmp_path / "x", tiny_config, "--set", "snake.substeps=7",
                    "--set", "gp.max_generations=0", "--no-report")
    assert r.exit_code == 0, r.output
    for run in (tmp_path / "x" / "runs").iterdir():
        assert json.loads((run / "config.json").read_text())["snake"]["substeps"] == 7
    r = _experiment("fig5-any", tmp_path / "y", tiny_config, "--set", "snake.substeps=0")
    assert r.exit_code == 2 and "snake.substeps" in r.output


def _report_rows(out, folder, heading, table, *options):
    """Write the report of ``out`` with ``options`` into ``folder``; check that it has the
    section ``heading``, with a median ratio, and return its table ``csv/table``: a row a run."""
    import csv

    r = runner.invoke(app, ["report", str(out), "--out", str(folder), *options])
    assert r.exit_code == 0, r.output
    text = (folder / "report.md").read_text()
    assert f"## {heading}" in text and "Median ratio" in text
    with (folder / "csv" / table).open() as f:
        rows = list(csv.DictReader(f))
    assert sorted(row["run"] for row in rows) == sorted(
        p.name for p in (out / "runs").iterdir())
    return text, rows


def test_report_runs_the_best_gaits_in_mujoco(fig5, tmp_path):
    pytest.importorskip("mujoco")
    out, _ = fig5
    _, rows = _report_rows(out, tmp_path / "rep", "Best-of-run gaits in MuJoCo", "mujoco.csv",
                           "--mujoco")
    for row in rows:
        ratio = float(row["fitness"]) / float(row["mujoco_fitness"])
        assert float(row["ratio"]) == pytest.approx(ratio)


def test_report_compares_ensembles_of_the_best_gaits_with_mujoco(fig5, tmp_path):
    pytest.importorskip("mujoco")
    out, _ = fig5
    text, rows = _report_rows(out, tmp_path / "rep", "Best-of-run gaits in MuJoCo", "mujoco.csv",
                              "--mujoco-copies", "2")  # implies --mujoco
    assert "of the 2-copy ensembles" in text
    for row in rows:
        ens, mj_ens = float(row["ensemble_fitness"]), float(row["mujoco_ensemble_fitness"])
        assert float(row["ensemble_ratio"]) == pytest.approx(ens / mj_ens)
    # the second copy is perturbed, so an ensemble is not its exact table's trial
    assert any(float(r["mujoco_ensemble_fitness"]) != float(r["mujoco_fitness"]) for r in rows)
    assert any(float(r["ensemble_fitness"]) != float(r["fitness"]) for r in rows)


def test_report_reruns_gaits_of_a_device_this_machine_lacks_on_the_cpu(fig5, tmp_path):
    import shutil

    out = tmp_path / "gpu-experiment"
    shutil.copytree(fig5[0], out, ignore=shutil.ignore_patterns("report"))
    for cfg_file in out.glob("runs/*/config.json"):  # as if evolved on a GPU this one lacks
        cfg = json.loads(cfg_file.read_text())
        cfg_file.write_text(json.dumps({**cfg, "device": "cuda:63"}))
    _, rows = _report_rows(out, tmp_path / "rep", "Best-of-run gaits at other physics steps",
                           "substeps.csv", "--substeps", "20")
    assert all(float(r["fitness_20"]) >= 0 for r in rows)


def test_report_runs_the_best_gaits_at_other_substeps(fig5, tmp_path, monkeypatch):
    from snakewarp import evaluate

    launches = []
    simulate = evaluate.simulate
    monkeypatch.setattr(evaluate, "simulate",
                        lambda angles, **kw: launches.append(len(angles)) or simulate(angles, **kw))
    out, _ = fig5
    text, rows = _report_rows(out, tmp_path / "rep", "Best-of-run gaits at other physics steps",
                              "substeps.csv", "--substeps", "40,20", "--device", "cpu")
    assert "ratio to 40" in text
    # the four runs (two seeds, two variants) share one trial setting: one launch of all four
    # gaits for their self contacts, then one per substep count (of their distinct tables)
    assert len(launches) == 3 and launches[0] == 4, launches
    for row in rows:
        assert row["substeps"] == "20" and 0.0 <= float(row["self_contact_share"]) <= 1.0
        # at the run's own step the gait scores what the run recorded, bit for bit
        assert float(row["fitness_20"]) == float(row["fitness"])
        assert float(row["ratio_40"]) == pytest.approx(
            float(row["fitness"]) / float(row["fitness_40"]))
    assert any(row["fitness_40"] != row["fitness"] for row in rows)  # the step matters
    for bad in ("0", "20,x"):
        r = runner.invoke(app, ["report", str(out), "--out", str(tmp_path / "bad"),
                                "--substeps", bad])
        assert r.exit_code == 2 and "substeps" in r.output, r.output
