"""Configuration of one evolution run: the GP (paper Table 1), the robot, the scene, the fitness.

Every field has the paper's value (or our documented choice) as its default; a YAML file may set
any subset, and unknown or invalid fields are rejected with the field's dotted path named.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from lpcsg import GPConfig
from snakewarp.rundir import read_json
from snakewarp.scene import SCENES, Scene
from snakewarp.snake import SnakeConfig


class ConfigError(ValueError):
    """A configuration file or value that cannot be used; the message names file and field."""


#: the ``scene`` of a run whose boxes are given in ``scene_boxes`` (a scene file, see ``load_scene``)
CUSTOM_SCENE = "custom"
#: most boxes a custom scene may have (every substep tests each sphere against each box whose
#: bounds overlap the snake's)
MAX_SCENE_BOXES = 1024


class SceneBox(BaseModel):
    """One axis-aligned box of a custom scene: min and max corners (x, y, z) in metres. The
    snake starts straight along x with its centre of mass at the origin, on the ground z = 0."""

    model_config = ConfigDict(extra="forbid")

    min: tuple[float, float, float]
    max: tuple[float, float, float]

    @model_validator(mode="after")
    def _a_real_box(self) -> SceneBox:
        for lo, hi, axis in zip(self.min, self.max, "xyz"):
            if not (abs(lo) <= 1e4 and abs(hi) <= 1e4):
                raise ValueError(f"{axis} corners must be finite and within 10 km, got {lo}, {hi}")
            if hi < lo:
                raise ValueError(f"max {axis} {hi} is below min {axis} {lo}")
        return self


class EvolveConfig(BaseModel):
    """Everything that determines one run (with the seed, it reproduces the run on CPU)."""

    model_config = ConfigDict(extra="forbid")

    gp: GPConfig = Field(default_factory=GPConfig)
    snake: SnakeConfig = Field(default_factory=SnakeConfig)
    scene: str = Field("flat", description="scene name, see snakewarp.scene.SCENES, or "
                       "'custom' for the boxes of scene_boxes")
    scene_seed: int = Field(0, ge=0, description="seed of randomly placed scene geometry")
    scene_boxes: list[SceneBox] = Field(
        default_factory=list, max_length=MAX_SCENE_BOXES,
        description="the boxes of a custom scene (scene: custom); a scene file given to "
        "--scene is copied here, so the run keeps its geometry")
    fitness: Literal["any", "forward", "tunnel"] = "any"
    damage: int = Field(0, ge=0, description="number of dead joints, evenly spread")
    fitness_replicas: int = Field(
        1, ge=1, le=64,
        description="trials per genotype, all but the first with the desired angles perturbed "
        "by fitness_noise_rad; the fitness is their mean. 1 is the paper's single trial, at "
        "which evolution often finds chaotic gaits: a 1 mrad perturbation took more than half "
        "the fitness of 10 of the 20 best-of-run gaits of Fig. 5 (bench/substeps.py --runs)")
    fitness_noise_rad: float = Field(
        1e-3, ge=0, le=0.1,
        description="standard deviation (rad) of the Gaussian perturbations of the replica "
        "trials (the same for every genotype of a generation)")
    fitness_resample: bool = Field(
        False,
        description="draw the replicas' perturbations anew each generation (seeded by the "
        "generation number) instead of once, so that evolution cannot fit them; every "
        "generation then re-evaluates the whole population (needs gp.cache_fitness false)")
    fitness_self_contact_max: float = Field(
        1.0, ge=0, le=1,
        description="largest share of a trial's control steps at which the snake may touch "
        "itself (two segments three or more apart; snakewarp.fitness.self_contact_share); a "
        "trial above it scores 0. 1, the paper's, allows any: evolution then finds gaits that "
        "press segments against each other, whose fitness is mostly this engine's self-contact "
        "friction (physics README, \"Self-contact friction creeps at the default step\"); with "
        "0, Fig. 5's gaits run at 2.16x MuJoCo's speed at 20 substeps and 0.99x at 320: the "
        "step's share is left")
    fitness_substeps: list[Annotated[int, Field(ge=1, le=1000)]] = Field(
        default_factory=list, max_length=8,
        description="other physics substep counts per control step at which every trial is "
        "simulated too; the fitness is the mean over snake.substeps and these. Empty, the "
        "paper's: the robot's own alone, at which evolution fits that one step's particular "
        "dynamics: Fig. 5's gaits as 8-copy ensembles run at 1.22x MuJoCo's fitness at the 20 "
        "substeps they were evolved at and 0.92-1.08x at 10, 40, 80 and 160. Scored over 20 "
        "and 30 they still run at 1.31x at 20, and 1.15-1.18x at 10 and 40: the fitted part "
        "spreads, it does not go (physics README, \"A whole Fig. 5 as ensembles\")")
    seed: int = Field(0, ge=0, description="seed of the run's numpy Generator")
    device: str = Field("cpu", description="Warp device: cpu, cuda:N, or cuda:N+cpu (the GPU "
                        "and the host's cores together, see snakewarp.physics.simulate)")

    @field_validator("scene")
    @classmethod
    def _known_scene(cls, v: str) -> str:
        if v not in (*SCENES, CUSTOM_SCENE):
            raise ValueError(f"unknown scene {v!r}; valid: {', '.join(SCENES)}, "
                             f"{CUSTOM_SCENE} (with scene_boxes) or a scene file")
        return v

    @field_validator("device")
    @classmethod
    def _known_device(cls, v: str) -> str:
        gpu = v.removesuffix("+cpu")
        if v != "cpu" and not (gpu.startswith("cuda:") and gpu[5:].isascii()
                               and gpu[5:].isdigit()):
            raise ValueError(f"device must be 'cpu', 'cuda:N' or 'cuda:N+cpu', got {v!r}")
        return v

    @model_validator(mode="after")
    def _damage_fits(self) -> EvolveConfig:
        if self.damage > self.snake.n_joints:
            raise ValueError(f"damage {self.damage} exceeds the {self.snake.n_joints} joints")
        return self

    @model_validator(mode="after")
    def _boxes_only_for_custom(self) -> EvolveConfig:
        if self.scene == CUSTOM_SCENE and not self.scene_boxes:
            raise ValueError("scene custom needs at least one box in scene_boxes")
        if self.scene != CUSTOM_SCENE and self.scene_boxes:
            raise ValueError(f"scene_boxes are only used with scene {CUSTOM_SCENE}, "
                             f"not with the built-in scene {self.scene!r}")
        return self

    @model_validator(mode="after")
    def _boxes_clear_the_start(self) -> EvolveConfig:
        if self.scene_boxes:
            self.custom_scene().check_start(self.snake, box_name="scene_boxes.{}")
        return self

    def custom_scene(self) -> Scene:
        """The Scene of ``scene_boxes`` (a custom scene's geometry)."""
        return Scene(self.scene, np.array([[b.min, b.max] for b in self.scene_boxes], np.float32))

    @model_validator(mode="after")
    def _resampling_is_consistent(self) -> EvolveConfig:
        if self.fitness_resample and self.fitness_replicas == 1:
            raise ValueError("fitness_resample needs fitness_replicas > 1")
        if self.fitness_resample and self.gp.cache_fitness:
            raise ValueError("fitness_resample needs gp.cache_fitness false: a cached fitness "
                             "would keep the score of an earlier generation's perturbations")
        return self


def _describe(err: ValidationError) -> str:
    parts = []
    for e in err.errors():
        loc = ".".join(str(x) for x in e["loc"]) or "(top level)"
        parts.append(f"{loc}: {e['msg']}")
    return "; ".join(parts)


def validate_config(data: dict, source: str = "<config>") -> EvolveConfig:
    """Build an EvolveConfig from a mapping, raising ConfigError that names the bad fields."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a mapping of fields, got {type(data).__name__}")
    try:
        return EvolveConfig.model_validate(data)
    except ValidationError as e:
        raise ConfigError(f"{source}: {_describe(e)}") from None


#: SnakeConfig fields added after runs were stored, with what those runs ran: the precise GPU
#: build before ``fast_math`` existed (eighth session), creeping self contacts before
#: ``self_static_friction`` (twentieth session)
_SNAKE_BEFORE_FIELD = {"fast_math": False, "self_static_friction": False}


def run_config(path: str | Path) -> EvolveConfig:
    """The resolved config a run directory stored (its ``config.json``), as that run ran: a
    field its version did not have takes the value that version ran
    (``_SNAKE_BEFORE_FIELD``), not today's default."""
    data = read_json(path)
    snake = data.get("snake") if isinstance(data, dict) else None
    if isinstance(snake, dict):
        data = {**data, "snake": {**_SNAKE_BEFORE_FIELD, **snake}}
    return validate_config(data, str(path))


def _read_yaml(path: Path):
    """The document of a YAML (or JSON) file, read with a safe loader; ConfigError names the
    file (and the line and column of a syntax error)."""
    try:
        raw = path.read_bytes()  # PyYAML detects UTF-8/UTF-16 and rejects undecodable bytes
    except OSError as e:
        raise ConfigError(f"{path}: cannot read ({e.strerror})") from None
    try:
        data = yaml.safe_load(raw)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f":{mark.line + 1}:{mark.column + 1}" if mark else ""
        raise ConfigError(f"{path}{where}: not valid YAML ({getattr(e, 'problem', e)})") from None
    except RecursionError:
        raise ConfigError(f"{path}: not valid YAML (nested too deeply)") from None
    except (ValueError, TypeError, KeyError, IndexError, AttributeError) as e:
        # PyYAML's constructors fail this way on explicit tags with bad values (!!int x)
        raise ConfigError(f"{path}: not valid YAML ({type(e).__name__}: {e})") from None
    return data


def load_config(path: str | Path) -> EvolveConfig:
    """Read a YAML (or JSON) config file with a safe loader."""
    path = Path(path)
    data = _read_yaml(path)
    return validate_config({} if data is None else data, str(path))


class SceneFile(BaseModel):
    """A scene file: ``boxes``, a list of ``{min: [x, y, z], max: [x, y, z]}`` in metres."""

    model_config = ConfigDict(extra="forbid")

    boxes: list[SceneBox] = Field(min_length=1, max_length=MAX_SCENE_BOXES)


def load_scene(path: str | Path) -> list[SceneBox]:
    """The boxes of a scene file (YAML or JSON, see ``SceneFile``); ConfigError names the file
    and the bad field (``boxes.2.max``)."""
    path = Path(path)
    data = _read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: a scene file is a mapping with a list of boxes, got "
                          f"{type(data).__name__}")
    try:
        return SceneFile.model_validate(data).boxes
    except ValidationError as e:
        raise ConfigError(f"{path}: {_describe(e)}") from None


def scene_overrides(scene: str | None) -> dict:
    """Config overrides of a ``--scene`` value: a built-in scene's name, or the path of a scene
    file (``*.yaml``, ``*.yml``, ``*.json``), whose boxes become a custom scene."""
    if scene is None:
        return {}
    if scene.endswith((".yaml", ".yml", ".json")) or Path(scene).is_file():
        boxes = load_scene(scene)
        return {"scene": CUSTOM_SCENE, "scene_boxes": [b.model_dump() for b in boxes]}
    return {"scene": scene, "scene_boxes": []}


def merge(cfg: EvolveConfig, overrides: dict) -> EvolveConfig:
    """A copy of ``cfg`` with dotted-path overrides (``{"gp.population_size": 50}``) validated."""
    data = cfg.model_dump()
    for dotted, value in overrides.items():
        if value is None:
            continue
        node = data
        *parents, leaf = dotted.split(".")
        for depth, key in enumerate(parents):
            if not isinstance(node.get(key), dict):
                raise ConfigError(f"command line: {'.'.join(parents[:depth + 1])}: no such "
                                  f"group of fields (setting {dotted})")
            node = node[key]
        node[leaf] = value
    return validate_config(data, "command line")


def snake_with_sets(snake: SnakeConfig, items: list[str] | None) -> SnakeConfig:
    """``snake`` with ``--set snake.FIELD=VALUE`` options applied and validated, for the tools
    that take a robot and nothing else of a run (bench/robustness.py, vs_mujoco.py,
    substeps.py); a field outside ``snake.`` is refused, not ignored."""
    overrides = parse_sets(items)
    other = [f for f in overrides if not f.startswith("snake.")]
    if other:
        raise ConfigError(f"--set {other[0]}: only snake.FIELD settings apply here (the robot)")
    return merge(EvolveConfig(snake=snake), overrides).snake


def parse_sets(items: list[str] | None) -> dict:
    """``--set FIELD=VALUE`` options as overrides for ``merge``: FIELD a dotted path of
    EvolveConfig (``snake.rolling_resistance_m``), VALUE read as YAML (numbers, true/false,
    lists)."""
    out = {}
    for item in items or []:
        field, eq, text = item.partition("=")
        if not eq or not field.strip() or not text.strip():
            raise ConfigError(f"--set {item!r}: expected FIELD=VALUE, e.g. "
                              "snake.rolling_resistance_m=0.0001")
        try:
            out[field.strip()] = yaml.safe_load(text)
        except (yaml.YAMLError, ValueError, TypeError) as e:
            raise ConfigError(f"--set {item!r}: the value is not valid YAML "
                              f"({getattr(e, 'problem', e)})") from None
    return out
