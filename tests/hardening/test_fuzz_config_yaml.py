"""Hand-written configs: ``load_config`` gives an EvolveConfig or a ConfigError naming a field or
line, whatever the YAML; nothing else escapes and nothing is executed."""

from __future__ import annotations

import time

import pytest
import yaml
from hardkit import (
    DEADLINE_MS,
    FUZZ_EXAMPLES,
    check_config,
    check_scene,
    config_document,
    config_mapping,
    scene_document,
)
from hypothesis import HealthCheck, given, settings

from snakewarp.config import ConfigError, load_config, scene_overrides

FUZZ = settings(max_examples=FUZZ_EXAMPLES, deadline=DEADLINE_MS, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.function_scoped_fixture])


@FUZZ
@given(config_document())
def test_random_yaml_documents(tmp_path, kind_text):
    _, text = kind_text
    p = tmp_path / "fuzz.yaml"
    p.write_text(text, encoding="utf-8")
    check_config(p)


@FUZZ
@given(config_mapping())
def test_random_mappings_of_real_fields(tmp_path, doc):
    p = tmp_path / "fuzz.yaml"
    p.write_text(yaml.safe_dump(doc))
    check_config(p)


YAML_BOMB = "".join(
    f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}" if i else "lol"] * 9) + "]\n" for i in range(9))


@pytest.mark.parametrize("text", [YAML_BOMB, YAML_BOMB.replace("l8:", "scene:"),
                                  YAML_BOMB.replace("l8:", "gp:"), "gp: &x {a: *x}\n",
                                  "scene: &x [*x]\n"],
                         ids=["alias-bomb", "alias-bomb-in-scene", "alias-bomb-in-gp",
                              "self-referencing-map", "self-referencing-list"])
def test_alias_bombs_and_cycles_are_refused_quickly(tmp_path, text):
    p = tmp_path / "bomb.yaml"
    p.write_text(text)
    t0 = time.perf_counter()
    with pytest.raises(ConfigError) as e:
        load_config(p)
    assert time.perf_counter() - t0 < 1.0
    assert len(str(e.value)) < 2000  # the message does not print the expanded document


@pytest.mark.parametrize("text", ["seed: !!python/object/apply:os.system ['touch {m}']\n",
                                  "seed: !!python/name:os.system\n",
                                  "gp: !!python/object/new:os.system ['touch {m}']\n"])
def test_python_tags_are_not_run(tmp_path, text):
    marker = tmp_path / "pwned"
    p = tmp_path / "c.yaml"
    p.write_text(text.format(m=marker))
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(p)
    assert not marker.exists()


def _refused_as_config_error(tmp_path, data: bytes | str):
    p = tmp_path / "c.yaml"
    p.write_bytes(data if isinstance(data, bytes) else data.encode())
    t0 = time.perf_counter()
    with pytest.raises(ConfigError) as e:
        load_config(p)
    assert time.perf_counter() - t0 < 5.0  # PyYAML needs ~1 s to reach the recursion limit
    assert str(e.value).startswith(str(p))


@pytest.mark.parametrize("text", ["!!int", "seed: !!int", "!!float", "!!bool", "!!timestamp",
                                  "seed: !!float x", "a: !!timestamp 2001-13-45"])
def test_bad_explicit_tags_are_config_errors(tmp_path, text):
    _refused_as_config_error(tmp_path, text)


@pytest.mark.parametrize("text", ["[" * 5000 + "]" * 5000, "gp: " + "{a: " * 2000 + "1" +
                                  "}" * 2000, "".join("  " * i + "a:\n" for i in range(2000))],
                         ids=["flow-list", "flow-map", "block-map"])
def test_deeply_nested_yaml_is_a_config_error(tmp_path, text):
    _refused_as_config_error(tmp_path, text)


@pytest.mark.parametrize("data", [b"\xff\xfe\x00garbage", "seed: 1\n".encode("utf-16"),
                                  b"seed: \xe9\n"], ids=["binary", "utf-16", "latin-1"])
def test_non_utf8_file_is_a_config_or_a_config_error(tmp_path, data):
    p = tmp_path / "c.yaml"
    p.write_bytes(data)
    try:  # a UTF-16 file with a byte-order mark may well be read; anything else is refused
        load_config(p)
    except ConfigError as e:
        assert str(e).startswith(str(p))


def test_huge_integer_is_a_config_error(tmp_path):
    _refused_as_config_error(tmp_path, "seed: " + "9" * 5000 + "\n")


@pytest.mark.parametrize("text", ["snake: {radius_m: .inf}\n", "snake: {mass_kg: .inf}\n",
                                  "snake: {dt_control_s: .inf}\n",
                                  "snake: {gravity_m_s2: .inf}\n"])
def test_non_finite_robot_parameters_are_refused(tmp_path, text):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match="snake"):
        load_config(p)


def test_nan_target_is_refused(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("gp: {target_fitness: .nan}\n")
    with pytest.raises(ConfigError, match="target_fitness"):
        load_config(p)


def test_non_ascii_device_number_is_refused(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text('device: "cuda:\u0663"\n', encoding="utf-8")
    with pytest.raises(ConfigError, match="device"):
        load_config(p)


@FUZZ
@given(scene_document())
def test_random_scene_files(tmp_path, kind_text):
    _, text = kind_text
    p = tmp_path / "scene.yaml"
    p.write_text(text, encoding="utf-8")
    check_scene(p)


def test_scene_alias_bomb_is_refused_quickly(tmp_path):
    p = tmp_path / "scene.yaml"
    p.write_text(YAML_BOMB.replace("l8:", "boxes:"))
    t0 = time.perf_counter()
    with pytest.raises(ConfigError):
        scene_overrides(str(p))
    assert time.perf_counter() - t0 < 1.0
