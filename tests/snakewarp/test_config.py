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


def test_unknown_field_is_named(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("gp:\n  populaton_size: 50\n")
    with pytest.raises(ConfigError, match=r"c.yaml: gp.populaton_size"):
        load_config(p)


def test_invalid_value_is_named(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("snake:\n  radius_m: -1\n")
    with pytest.raises(ConfigError, match=r"snake.radius_m"):
        load_config(p)


def test_bad_yaml_names_line(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("seed: 1\ngp: [unclosed\n")
    with pytest.raises(ConfigError, match=r"c.yaml:\d+:\d+: not valid YAML"):
        load_config(p)


def test_yaml_is_loaded_safely(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("seed: !!python/object/apply:os.system ['echo pwned']\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(p)


def test_top_level_must_be_mapping(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="expected a mapping"):
        load_config(p)


def test_merge_overrides_and_validates():
    c = merge(EvolveConfig(), {"gp.population_size": 10, "seed": None})
    assert c.gp.population_size == 10 and c.seed == 0
    with pytest.raises(ConfigError, match="fitness"):
        merge(c, {"fitness": "sideways"})
