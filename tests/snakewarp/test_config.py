from pathlib import Path

import numpy as np
import pytest

from snakewarp.config import ConfigError, EvolveConfig, load_config, merge


def test_defaults_are_the_papers():
    c = EvolveConfig()
    assert c.gp.population_size == 200
    assert c.gp.elitism == 4
    assert c.gp.max_generations == 40
    assert c.gp.target_fitness == 100
    assert c.snake.n_steps == 180 and c.snake.dt_control_s == 0.05
    assert c.snake.n_segments == 15


def test_yaml_subset(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("seed: 3\ngp:\n  population_size: 50\nsnake:\n  n_steps: 20\n")
    c = load_config(p)
    assert (c.seed, c.gp.population_size, c.snake.n_steps) == (3, 50, 20)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("gp:\n  populaton_size: 50\n", r"c.yaml: gp.populaton_size"),
        ("snake:\n  radius_m: -1\n", r"snake.radius_m"),
        ("seed: 1\ngp: [unclosed\n", r"c.yaml:\d+:\d+: not valid YAML"),
        ("seed: !!python/object/apply:os.system ['echo pwned']\n", "not valid YAML"),
        ("- 1\n- 2\n", "expected a mapping"),
    ],
    ids=["unknown-field-named", "invalid-value-named", "bad-yaml-names-line",
         "loaded-safely", "top-level-must-be-mapping"],
)
def test_bad_config_is_refused_with_its_place_named(tmp_path, text, message):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_config(p)


def test_merge_overrides_and_validates():
    c = merge(EvolveConfig(), {"gp.population_size": 10, "seed": None})
    assert c.gp.population_size == 10 and c.seed == 0
    with pytest.raises(ConfigError, match="fitness"):
        merge(c, {"fitness": "sideways"})


@pytest.mark.parametrize("device", ["cpu", "cuda:0", "cuda:12", "cuda:0+cpu"])
def test_devices_accepted(device):
    assert EvolveConfig(device=device).device == device


@pytest.mark.parametrize("device", ["gpu", "cuda:", "cuda:x", "cpu+cuda:0", "cuda:0+gpu"])
def test_unknown_device_is_refused_with_the_forms_named(device):
    with pytest.raises(ValueError, match="cuda:N\\+cpu"):
        EvolveConfig(device=device)


WALL = "boxes:\n  - {min: [0.8, -1, 0], max: [0.9, 1, 0.1]}\n"


def test_scene_file_becomes_a_custom_scene_kept_in_the_config(tmp_path):
    from snakewarp.config import scene_overrides
    from snakewarp.evaluate import SnakeEvaluator

    p = tmp_path / "wall.yaml"
    p.write_text(WALL)
    c = merge(EvolveConfig(), scene_overrides(str(p)))
    assert c.scene == "custom" and len(c.scene_boxes) == 1
    # the resolved config carries the geometry, so the run does not depend on the file
    again = EvolveConfig.model_validate_json(c.model_dump_json())
    box = SnakeEvaluator.from_config(again).scene.boxes
    assert box == pytest.approx(np.array([[[0.8, -1.0, 0.0], [0.9, 1.0, 0.1]]]))
    # back to a built-in scene: the boxes go
    assert merge(c, scene_overrides("tunnel")).scene_boxes == []


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("boxes:\n  - {min: [0, 0, 0], max: [1, -1, 1]}\n",
         r"wall.yaml: boxes.0: Value error, max y -1.0 is below min y 0.0"),
        ("boxes:\n  - {min: [0, 0, 0], max: [1, 1]}\n", r"wall.yaml: boxes.0.max"),
        ("boxes:\n  - {min: [0, 0, 0], max: [1, 1, .nan]}\n", r"boxes.0: .*finite"),
        ("boxes:\n  - {min: [0, 0, 0], max: [1, 1, 1], colour: red}\n", r"boxes.0.colour"),
        ("boxes: []\n", r"wall.yaml: boxes: List should have at least 1 item"),
        ("walls: 3\n", r"wall.yaml: boxes: Field required; walls"),
        ("boxes: [unclosed\n", r"wall.yaml:\d+:\d+: not valid YAML"),
        ("- 1\n", r"wall.yaml: a scene file is a mapping"),
    ],
    ids=["inverted-box", "short-corner", "nan", "unknown-field", "empty", "no-boxes",
         "bad-yaml", "not-a-mapping"],
)
def test_bad_scene_file_is_refused_with_its_place_named(tmp_path, text, message):
    from snakewarp.config import scene_overrides

    p = tmp_path / "wall.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=message):
        scene_overrides(str(p))


def test_missing_scene_file_and_inconsistent_custom_scene_are_refused(tmp_path):
    from snakewarp.config import scene_overrides

    with pytest.raises(ConfigError, match="nowhere.yaml: cannot read"):
        scene_overrides(str(tmp_path / "nowhere.yaml"))
    with pytest.raises(ConfigError, match="scene custom needs at least one box"):
        merge(EvolveConfig(), {"scene": "custom"})
    with pytest.raises(ConfigError, match="only used with scene custom"):
        merge(EvolveConfig(), {"scene_boxes": [{"min": [0, 0, 0], "max": [1, 1, 1]}]})
    with pytest.raises(ConfigError, match="unknown scene 'moon'.*scene file"):
        merge(EvolveConfig(), scene_overrides("moon"))


def test_a_custom_scene_that_overlaps_the_starting_pose_is_refused(tmp_path):
    from snakewarp.config import scene_overrides

    p = tmp_path / "arena.yaml"
    p.write_text("boxes:\n  - {min: [2, 2, 0], max: [3, 3, 1]}\n"
                 "  - {min: [0.5, -1, 0], max: [0.6, 1, 0.1]}\n")
    over = scene_overrides(str(p))  # valid boxes: where the snake starts is not known yet
    with pytest.raises(ConfigError, match=r"scene_boxes.1 \(min \(0.5, -1, 0\), max \(0.6, 1, "
                                          r"0.1\)\) overlaps segment 1 of the snake's starting "
                                          r"pose by 50.0 mm"):
        merge(EvolveConfig(), over)
    # a shorter snake clears it: the check follows the robot
    assert merge(EvolveConfig(), {**over, "snake.n_segments": 5}).scene == "custom"


def test_an_experiment_preset_names_its_scene_over_a_custom_one(tmp_path):
    from snakewarp.experiment import plan_experiment

    base = merge(EvolveConfig(), {"scene": "custom",
                                  "scene_boxes": [{"min": [1, 1, 0], "max": [2, 2, 1]}]})
    grammar = (Path(__file__).resolve().parents[2] / "grammars" / "snake.bnf").read_text()
    specs = plan_experiment("fig7-tunnel", tmp_path / "exp", grammar, runs=1, base=base)
    assert {(s.cfg.scene, len(s.cfg.scene_boxes)) for s in specs} == {("tunnel", 0)}


def test_set_options_become_validated_overrides():
    from snakewarp.config import parse_sets

    sets = parse_sets(["snake.rolling_resistance_m=0.0001", "gp.cache_fitness=false",
                       "seed = 7"])
    assert sets == {"snake.rolling_resistance_m": 1e-4, "gp.cache_fitness": False, "seed": 7}
    c = merge(EvolveConfig(), sets)
    assert (c.snake.rolling_resistance_m, c.gp.cache_fitness, c.seed) == (1e-4, False, 7)
    for bad, message in [("seed", "expected FIELD=VALUE"), ("seed=", "expected FIELD=VALUE"),
                         ("seed=[1", "not valid YAML")]:
        with pytest.raises(ConfigError, match=message):
            parse_sets([bad])
    with pytest.raises(ConfigError, match="snake.radius: Extra inputs"):
        merge(EvolveConfig(), parse_sets(["snake.radius=0.1"]))
    with pytest.raises(ConfigError, match="robot: no such group of fields"):
        merge(EvolveConfig(), parse_sets(["robot.radius_m=0.1"]))
    with pytest.raises(ConfigError, match=r"seed: no such group of fields \(setting seed.x\)"):
        merge(EvolveConfig(), parse_sets(["seed.x=1"]))


def test_a_run_config_from_before_fast_math_keeps_the_precise_gpu_build(tmp_path):
    """A run's stored config.json is read as that run ran: one written before
    SnakeConfig.fast_math existed resumes with the precise GPU build, one that ran the
    precise build (the default in the twentieth and twenty-first sessions) keeps it, and one
    from before self_static_friction resumes with creeping self contacts, as it ran."""
    from snakewarp.config import run_config
    from snakewarp.rundir import write_json

    stored = EvolveConfig().model_dump(mode="json")
    assert stored["snake"]["fast_math"] is True  # today's defaults
    assert stored["snake"]["self_static_friction"] is True
    stored["snake"]["fast_math"] = False
    write_json(tmp_path / "new.json", stored)
    assert run_config(tmp_path / "new.json").snake.fast_math is False
    del stored["snake"]["fast_math"]
    del stored["snake"]["self_static_friction"]
    write_json(tmp_path / "old.json", stored)
    old = run_config(tmp_path / "old.json")
    assert old.snake.fast_math is False and old.snake.self_static_friction is False
    assert old.model_dump(exclude={"snake"}) == EvolveConfig().model_dump(exclude={"snake"})
    stored["snake"]["n_segments"] = 1  # a bad stored field is still named with its file
    write_json(tmp_path / "bad.json", stored)
    with pytest.raises(ConfigError, match=r"bad\.json: snake\.n_segments"):
        run_config(tmp_path / "bad.json")
