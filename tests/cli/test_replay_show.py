import json

from typer.testing import CliRunner

from cli.app import app
from clikit import GRAMMAR

runner = CliRunner()


def _run(tmp_path, tiny_config):
    out = tmp_path / "run"
    r = runner.invoke(app, ["evolve", "--grammar", str(GRAMMAR), "--config", str(tiny_config),
                            "--out", str(out), "--plain", "--no-replay"])
    assert r.exit_code == 0, r.output
    return out


def test_replay_run_dir_and_genotype_file(tmp_path, tiny_config):
    run = _run(tmp_path, tiny_config)
    r = runner.invoke(app, ["replay", str(run), "--no-gif"])
    assert r.exit_code == 0, r.output
    rep = json.loads((run / "replay" / "replay.json").read_text())
    assert rep["fitness"] == rep["recorded_fitness"]
    text = (run / "replay" / "fitness.txt").read_text()
    assert "recorded" in text and "servo torque" in text and "plausibility" in text
    assert "self contacts" in text and 0.0 <= rep["self_contact_share"] <= 1.0
    assert 0.0 <= rep["over_torque_share"] <= 1.0 and rep["max_torque_ratio"] >= 0.0
    assert 0.0 <= rep["max_speed_m_s"] < 20.0 and rep["max_penetration_m"] < 0.005
    # a bare genotype file replays with default settings (180 steps here, not the run's 20)
    r = runner.invoke(app, ["replay", str(run / "best.xml"), "--grammar", str(GRAMMAR),
                            "--out", str(tmp_path / "rep2"), "--no-gif", "--scene", "pen"])
    assert r.exit_code == 0, r.output
    rep2 = json.loads((tmp_path / "rep2" / "replay.json").read_text())
    assert rep2["scene"] == "pen" and rep2["recorded_fitness"] is None
    assert rep["recorded_physics"] == rep["physics"] and rep2["recorded_physics"] is None
    # a run recorded by other physics code: the recorded fitness is shown with that said
    meta = json.loads((run / "meta.json").read_text())
    (run / "meta.json").write_text(json.dumps({**meta, "physics": "0123456789abcdef"}))
    r = runner.invoke(app, ["replay", str(run), "--no-gif", "--out", str(tmp_path / "rep3")])
    assert r.exit_code == 0, r.output
    assert "with other physics code: 0123456789abcdef" in (tmp_path / "rep3" / "fitness.txt"
                                                           ).read_text()


def test_replay_rejects_a_genotype_the_grammar_cannot_derive(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<GP><nonsense/></GP>")
    r = runner.invoke(app, ["replay", str(bad), "--grammar", str(GRAMMAR)])
    assert r.exit_code == 2 and "error" in r.output


def test_show_prints_both_formulas(tmp_path, tiny_config):
    run = _run(tmp_path, tiny_config)
    r = runner.invoke(app, ["show", str(run)])
    assert r.exit_code == 0, r.output
    assert "horizontal" in r.output and "vertical" in r.output and "fitness" in r.output


def test_ensemble_fitness_run_replays_to_its_record(tmp_path, tiny_config):
    """With --fitness-replicas the run scores the mean of perturbed trials; replay shows that
    ensemble score (equal to the record) beside the single exact trial it draws."""
    out = tmp_path / "run"
    r = runner.invoke(app, ["evolve", "--grammar", str(GRAMMAR), "--config", str(tiny_config),
                            "--fitness-replicas", "2", "--out", str(out), "--plain",
                            "--no-replay"])
    assert r.exit_code == 0, r.output
    assert json.loads((out / "config.json").read_text())["fitness_replicas"] == 2
    r = runner.invoke(app, ["replay", str(out), "--no-gif"])
    assert r.exit_code == 0, r.output
    rep = json.loads((out / "replay" / "replay.json").read_text())
    assert rep["fitness_replicas"] == 2
    assert abs(rep["ensemble_fitness"] - rep["recorded_fitness"]) < 1e-9
    assert "ensemble" in (out / "replay" / "fitness.txt").read_text()
    r = runner.invoke(app, ["evolve", "--grammar", str(GRAMMAR), "--config", str(tiny_config),
                            "--fitness-replicas", "0", "--out", str(tmp_path / "bad")])
    assert r.exit_code != 0 and "fitness_replicas" in r.output


def test_evolve_and_replay_in_a_scene_file(tmp_path, tiny_config):
    """A user's scene file: the run keeps its boxes (the file may go), replays to its record,
    and the same boxes as the built-in tunnel score exactly what the tunnel scores."""
    import numpy as np
    import yaml

    from snakewarp.config import EvolveConfig, merge
    from snakewarp.evaluate import SnakeEvaluator
    from snakewarp.scene import Scene
    from snakewarp.snake import SnakeConfig

    tunnel = Scene.tunnel(SnakeConfig()).boxes.astype(float)
    scene = tmp_path / "my tunnel.yaml"
    scene.write_text(yaml.safe_dump(
        {"boxes": [{"min": b[0].tolist(), "max": b[1].tolist()} for b in tunnel]}))
    out = tmp_path / "run"
    r = runner.invoke(app, ["evolve", "--grammar", str(GRAMMAR), "--config", str(tiny_config),
                            "--out", str(out), "--plain", "--no-replay", "--scene", str(scene),
                            "--fitness", "tunnel"])
    assert r.exit_code == 0, r.output
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["scene"] == "custom" and len(cfg["scene_boxes"]) == 2
    scene.unlink()
    r = runner.invoke(app, ["replay", str(out), "--no-gif"])
    assert r.exit_code == 0, r.output
    rep = json.loads((out / "replay" / "replay.json").read_text())
    assert rep["scene"] == "custom" and rep["fitness"] == rep["recorded_fitness"]
    custom = merge(EvolveConfig(), {"scene": "custom", "scene_boxes": cfg["scene_boxes"],
                                    "fitness": "tunnel", "snake.n_steps": 20})
    phen = [rep["phenotype"], "(sin (- (* time 6.2832) segment_id)) ; (cos (* time 6.2832))"]
    same = SnakeEvaluator.from_config(merge(custom, {"scene": "tunnel", "scene_boxes": []}))
    assert np.array_equal(SnakeEvaluator.from_config(custom)(phen), same(phen))
    flat = SnakeEvaluator.from_config(merge(custom, {"scene": "flat", "scene_boxes": []}))
    assert not np.array_equal(flat(phen), same(phen))  # the walls matter to these gaits


def test_bad_scene_file_stops_evolve_naming_it(tmp_path, tiny_config):
    scene = tmp_path / "arena.yaml"
    scene.write_text("boxes:\n  - {min: [0, 0, 0], max: [1, 1]}\n")
    r = runner.invoke(app, ["evolve", "--grammar", str(GRAMMAR), "--config", str(tiny_config),
                            "--out", str(tmp_path / "run"), "--plain", "--scene", str(scene)])
    assert r.exit_code == 2 and "arena.yaml: boxes.0.max" in r.output
    assert not (tmp_path / "run").exists()


def test_set_reaches_any_config_field_on_evolve_and_replay(tmp_path, tiny_config):
    out = tmp_path / "run"
    r = runner.invoke(app, ["evolve", "--grammar", str(GRAMMAR), "--config", str(tiny_config),
                            "--out", str(out), "--plain", "--no-replay",
                            "--set", "snake.rolling_resistance_m=0.0001", "--set", "gp.elitism=3"])
    assert r.exit_code == 0, r.output
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["snake"]["rolling_resistance_m"] == 1e-4 and cfg["gp"]["elitism"] == 3
    r = runner.invoke(app, ["replay", str(out), "--no-gif"])
    assert r.exit_code == 0, r.output
    same = json.loads((out / "replay" / "replay.json").read_text())
    assert same["fitness"] == same["recorded_fitness"]
    # replayed under other physics: not the run's conditions, so no recorded fitness beside it
    r = runner.invoke(app, ["replay", str(out), "--no-gif", "--out", str(tmp_path / "free"),
                            "--set", "snake.rolling_resistance_m=0"])
    assert r.exit_code == 0, r.output
    assert json.loads((tmp_path / "free" / "replay.json").read_text())["recorded_fitness"] is None
    r = runner.invoke(app, ["replay", str(out), "--set", "snake.radius=1"])
    assert r.exit_code == 2 and "snake.radius: Extra inputs are not permitted" in r.output


def test_replay_beside_mujoco(tmp_path, tiny_config):
    import pytest

    pytest.importorskip("mujoco")
    run = _run(tmp_path, tiny_config)
    r = runner.invoke(app, ["replay", str(run), "--no-gif", "--mujoco", "--damage", "2"])
    assert r.exit_code == 0, r.output
    rep = json.loads((run / "replay" / "replay.json").read_text())
    assert rep["mujoco_timestep_s"] == 1e-4 and -180 <= rep["mujoco_heading_deg"] <= 180
    # fitness 100 = twice the body length (1.5 m) in the trial (20 steps of 50 ms here)
    assert rep["mujoco_fitness"] == pytest.approx(100 * rep["mujoco_speed_m_s"] * 1.0 / 3.0)
    assert rep["mujoco_speed_m_s"] > 0 and "this engine's fitness is" in r.output
    assert "mujoco_ensemble_fitness" not in rep  # the run scored one trial a genotype
    # scored as the mean of perturbed replicas: MuJoCo runs the same replicas
    r = runner.invoke(app, ["replay", str(run), "--no-gif", "--mujoco", "--out",
                            str(tmp_path / "ens"), "--set", "fitness_replicas=3"])
    assert r.exit_code == 0, r.output
    ens = json.loads((tmp_path / "ens" / "replay.json").read_text())
    assert ens["mujoco_ensemble_fitness"] >= 0 and ens["ensemble_fitness"] is not None
    assert "mujoco ens." in r.output and "the same 3 trials in MuJoCo" in r.output
