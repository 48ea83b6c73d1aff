"""GP parameters: the paper's Table 1 as defaults, plus our documented choices."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from lpcsg._context import CONTEXTS

__all__ = ["GPConfig"]


class GPConfig(BaseModel):
    """Parameters of one GP run. Table 1 values are the defaults; the rest are our choices.

    Depth counts nodes on the longest root-to-leaf path of the derivation tree (each snake
    expression level takes two: ``STM`` and ``STM1``/``STM2``); size counts nodes.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    # Table 1
    population_size: int = Field(200, ge=2, description="individuals per generation")
    tournament_size: int = Field(2, ge=1, description="entrants per tournament (binary)")
    selection_ratio: float = Field(0.1, gt=0, le=1,
                                   description="mating pool size / population size")
    reproduction_ratio: float = Field(0.9, ge=0, le=1, description=(
        "probability that an N_CO offspring comes from crossover (else a copy of a parent)"))
    elitism: int = Field(4, ge=0, description="best individuals copied unchanged")
    mutation_ratio: float = Field(0.01, ge=0, le=1, description=(
        "probability that an N_CO offspring is then changed by canonical subtree mutation"))
    max_generations: int = Field(40, ge=0, description="stop at this generation (0 = initial)")
    target_fitness: float = Field(100.0, description="stop when best fitness exceeds this")
    # Variant and LMS (Section 3)
    variant: Literal["lms", "canonical"] = "lms"
    context: str = Field("preceding", description="context extractor: preceding | ancestors")
    k: int = Field(3, ge=1, description="context length (symbols or ancestors)")
    max_age: int = Field(4, ge=1, description=(
        "LMS entries added this many generations ago or more are deleted"))
    min_entries: int = Field(300, ge=0, description="LMS table lower bound on entries")
    max_entries: int = Field(500, ge=1, description="LMS table upper bound on entries")
    k_lms_max: int = Field(5, ge=0, description="K_LMS = k_lms_max - min(k_lms_max, C_s)")
    # Tree limits (our choices; the paper gives none)
    init_min_depth: int = Field(6, ge=1, description="ramped half-and-half lowest depth")
    init_max_depth: int = Field(12, ge=1, description="ramped half-and-half highest depth")
    max_depth: int = Field(20, ge=1, description="depth limit of every tree")
    max_size: int = Field(300, ge=1, description="node limit of every tree")
    mutation_max_depth: int = Field(8, ge=1, description="depth limit of a mutation's subtree")
    cache_fitness: bool = Field(True, description=(
        "reuse the fitness of a phenotype evaluated in the previous generation (elites, "
        "copies) or earlier in the same batch instead of asking for it again; assumes a "
        "deterministic fitness function"))

    @field_validator("context")
    @classmethod
    def _known_context(cls, v: str) -> str:
        CONTEXTS.get(v)  # raises ValueError listing the valid names
        return v

    @field_validator("target_fitness")
    @classmethod
    def _target_not_nan(cls, v: float) -> float:
        if v != v:  # NaN: no fitness ever exceeds it, nor fails to; inf means "no target"
            raise ValueError("target_fitness must not be NaN (use inf for no target)")
        return v

    @model_validator(mode="after")
    def _consistent(self) -> GPConfig:
        if self.min_entries > self.max_entries:
            raise ValueError(f"min_entries ({self.min_entries}) > max_entries "
                             f"({self.max_entries})")
        if self.init_min_depth > self.init_max_depth:
            raise ValueError(f"init_min_depth ({self.init_min_depth}) > init_max_depth "
                             f"({self.init_max_depth})")
        if self.init_max_depth > self.max_depth:
            raise ValueError(f"init_max_depth ({self.init_max_depth}) > max_depth "
                             f"({self.max_depth})")
        if self.elitism >= self.population_size:
            raise ValueError(f"elitism ({self.elitism}) must be < population_size "
                             f"({self.population_size})")
        return self

    @property
    def mating_pool_size(self) -> int:
        """Members of the mating pool: round(selection_ratio * population_size), at least 2."""
        return max(2, round(self.selection_ratio * self.population_size))
