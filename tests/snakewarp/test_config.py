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
