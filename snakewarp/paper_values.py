"""The numbers the paper (Section 4) states, per experiment preset, each with its sentence.

Source: ``../shared/paper/learned-mutation-strategies-snakebot.md``. Only numbers the text
states are here; the figures themselves are not digitised. ``quantity`` names what
``snakewarp.report`` computes from our runs to put beside the paper's value:

``effort_generations``
    minimum computational effort at z = 0.9, in generations: ``I_min(M, i, 0.9) / M``.
``effort_speedup``
    canonical / LMS minimum effort at z = 0.9 (``lpcsg.stats.effort_ratio``).
``convergence_speedup``
    ``lpcsg.stats.convergence_ratio`` of the mean best-fitness curves (canonical / LMS
    generations to reach the level both variants reach).
``final_success_probability``
    P(M, i) at the last generation.
``recovery_generation``
    first generation at which the mean over runs of Fd / Fh reaches 1.
``final_recovery``
    mean over runs of Fd / Fh at the last generation (fraction, 1 = previous velocity).
"""

from __future__ import annotations

from dataclasses import dataclass

QUANTITIES = (
    "effort_generations",
    "effort_speedup",
    "convergence_speedup",
    "final_success_probability",
    "recovery_generation",
    "final_recovery",
)


@dataclass(frozen=True)
class PaperValue:
    """One published number: what it measures, for which variant (None: a comparison)."""

    quantity: str
    value: float
    variant: str | None
    sentence: str
    figure: str
    approx: bool = True  # the paper says "about", "almost"
    damaged_segments: int | None = None  # Fig. 14 condition

    def __post_init__(self) -> None:
        if self.quantity not in QUANTITIES:
            raise ValueError(f"unknown quantity {self.quantity!r}; valid: {', '.join(QUANTITIES)}")
        if self.variant not in (None, "lms", "canonical"):
            raise ValueError(f"unknown variant {self.variant!r}; valid: lms, canonical, None")


_FIG5 = (
    "As Figure 5c illustrates, incorporating LMS in GP is associated with computational effort "
    "(required to achieve probability of success 0.9) of about 20 generations, which is about "
    "1.6 times faster than canonical GP with CFG."
)
_FIG6 = (
    "The results also demonstrate that GP with LMS in average converges almost 4 times faster "
    "and to higher values than canonical GP."
)
_FIG7 = (
    "As the fitness convergence characteristics of 10 independent runs (Figure 7a and Figure 7b) "
    "illustrate, GP with LMS is almost twice faster than canonical GP."
)
_FIG8_EFFORT = (
    "The results of adaptation of Snakebot, shown in Figure 8 demonstrate that the computational "
    "effort (required to reach fitness values of 100 with probability of success 0.9) of GP with "
    "LMS is about 20 generations."
)
_FIG8_CANONICAL = (
    "Conversely, only half of all runs of canonical GP achieve the targeted fitness value, "
    "implying that the corresponding probability of success converges to the value of 0.5."
)
_FIG14_1 = (
    "As Figure 14 depicts, Snakebot recovers completely from the damage to single segment "
    "attaining its previous velocity in 25 generations with canonical GP, and only in 7 "
    "generations with GP with LMS"
)
_FIG14_2 = (
    "Snakebots recovers to average of 94% (Canonical GP) and 100% (GP with LMS) of its previous "
    "velocity in the case where 2 segments are damaged."
)
_FIG14_4_8 = (
    "With 4 and 8 damaged segments the degree of recovery is 77% (Canonical GP) and 92% (GP with "
    "LMS), and 68% (Canonical GP) and 72% (GP with LMS) respectively."
)


def _damage(quantity: str, value: float, variant: str, sentence: str, n: int) -> PaperValue:
    return PaperValue(
        quantity, value, variant, sentence, "Fig. 14", approx=False, damaged_segments=n
    )


#: Preset name -> the paper's values for it. "fig11-13-generality" states no number.
PAPER_VALUES: dict[str, tuple[PaperValue, ...]] = {
    "fig5-any": (
        PaperValue("effort_generations", 20.0, "lms", _FIG5, "Fig. 5c"),
        PaperValue("effort_speedup", 1.6, None, _FIG5, "Fig. 5c"),
    ),
    "fig6-forward": (PaperValue("convergence_speedup", 4.0, None, _FIG6, "Fig. 6a, 6b"),),
    "fig7-tunnel": (PaperValue("convergence_speedup", 2.0, None, _FIG7, "Fig. 7a, 7b"),),
    "fig8-challenging": (
        PaperValue("effort_generations", 20.0, "lms", _FIG8_EFFORT, "Fig. 8c"),
        PaperValue(
            "final_success_probability", 0.5, "canonical", _FIG8_CANONICAL, "Fig. 8c", approx=False
        ),
    ),
    "fig11-13-generality": (),
    "fig14-damage": (
        _damage("recovery_generation", 25, "canonical", _FIG14_1, 1),
        _damage("recovery_generation", 7, "lms", _FIG14_1, 1),
        _damage("final_recovery", 1.0, "canonical", _FIG14_1, 1),
        _damage("final_recovery", 1.0, "lms", _FIG14_1, 1),
        _damage("final_recovery", 0.94, "canonical", _FIG14_2, 2),
        _damage("final_recovery", 1.00, "lms", _FIG14_2, 2),
        _damage("final_recovery", 0.77, "canonical", _FIG14_4_8, 4),
        _damage("final_recovery", 0.92, "lms", _FIG14_4_8, 4),
        _damage("final_recovery", 0.68, "canonical", _FIG14_4_8, 8),
        _damage("final_recovery", 0.72, "lms", _FIG14_4_8, 8),
    ),
}

#: What the paper says of an experiment that states no number.
PAPER_NOTES: dict[str, str] = {
    "fig11-13-generality": (
        "The generality of the evolved via GP with LMS robust sidewinding gaits is demonstrated "
        "by the ease with which Snakebot, evolved in known challenging terrain overcomes various "
        "types of unanticipated obstacles such as a pile of boxes, a burial under boxes, and "
        "small walls, as illustrated in Figures 11, 12, and 13."
    ),
}


def preset_for(name: str) -> str | None:
    """The preset an experiment name belongs to: exact, else the longest preset it starts with."""
    if name in PAPER_VALUES:
        return name
    matches = [p for p in PAPER_VALUES if name.startswith(p)]
    return max(matches, key=len) if matches else None


def paper_values(name: str, damaged_segments: int | None = None) -> tuple[PaperValue, ...]:
    """The paper's values for experiment ``name`` (and, for Fig. 14, that damage condition)."""
    preset = preset_for(name)
    if preset is None:
        return ()
    values = PAPER_VALUES[preset]
    if any(v.damaged_segments is not None for v in values):
        values = tuple(v for v in values if v.damaged_segments == damaged_segments)
    return values
