"""Textbook reference gaits for the Snakebot as desired-angle tables.

Every gait returns a float32 table ``[steps, joints, 2]`` of desired joint angles in radians,
clamped to ``+-snake.joint_limit_rad``: ``[..., 0]`` is the horizontal actuator (rotation about
the vertical axis), ``[..., 1]`` the vertical actuator. Time is ``t = step * dt_control_s`` and
joint ``j = 0`` is the joint next to the head. Stack tables with ``np.stack`` for a population.

All gaits are discrete serpenoid waves (Hirose, *Biologically Inspired Robots: Snake-like
Locomotors and Manipulators*, 1993): a joint follows

    phi_j(t) = A * sin(omega * t - beta * j + delta),   omega = 2 pi / period_s,
    beta = 2 pi * waves / n_joints,

so ``waves`` spatial periods fit along the body and the wave runs from head (j = 0) to tail
(negative ``waves``: tail to head, as ``rectilinear`` uses).
Hirose's serpenoid curve has curvature varying sinusoidally along the body; sampled at the joints,
its relative joint angles are exactly this travelling sine (joint amplitude ``A = 2 alpha
sin(beta / 2)`` for a winding angle ``alpha``). Two-plane gaits add a vertical wave with its own
amplitude and phase offset ``delta`` (Tesch et al., "Parameterized and scripted gaits for modular
snake robots", Advanced Robotics 23, 2009, the "gait equation"). Sidewinding sets the vertical
wave a quarter period behind the horizontal one, so the body is lifted where its horizontal
curvature is zero and touches down near the crests, the static contact patches of sidewinding
(Gong, Hatton & Choset, "Conical sidewinding", ICRA 2012; Hatton & Choset, "Sidewinding on
slopes", ICRA 2010; Gong et al., "Kinematic gait synthesis for snake robots", IJRR 35, 2016).
The sign of the quarter-period offset picks the direction of travel.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial

import numpy as np

from snakewarp.snake import SnakeConfig

__all__ = [
    "REFERENCE_GAITS",
    "lateral_undulation",
    "mirror",
    "perturbed_copies",
    "rectilinear",
    "rolling",
    "serpenoid",
    "sidewinding",
    "zero",
]


def serpenoid(
    snake: SnakeConfig,
    *,
    amp_h: float,
    amp_v: float,
    waves_h: float,
    waves_v: float,
    period_s: float,
    phase_v: float = 0.0,
    offset_h: float = 0.0,
    steps: int | None = None,
) -> np.ndarray:
    """Two-plane serpenoid gait, clamped to the joint limits.

    horizontal_j(t) = offset_h + amp_h * sin(omega t - 2 pi waves_h j / n_joints)
    vertical_j(t)   =            amp_v * sin(omega t - 2 pi waves_v j / n_joints + phase_v)

    Args are joint-angle amplitudes (rad), spatial wave counts along the body, the temporal
    period (s; ``math.inf`` holds the pose still) and the vertical phase lead (rad).
    ``steps`` defaults to ``snake.n_steps``. Returns float32 ``[steps, n_joints, 2]``.
    """
    n_steps = snake.n_steps if steps is None else steps
    if n_steps < 1:
        raise ValueError(f"serpenoid: steps must be >= 1, got {n_steps}")
    if not period_s > 0:
        raise ValueError(f"serpenoid: period_s must be > 0, got {period_s}")
    n_joints = snake.n_joints
    t = (np.arange(n_steps, dtype=np.float64) * snake.dt_control_s)[:, None]
    j = np.arange(n_joints, dtype=np.float64)[None, :]
    omega = 0.0 if math.isinf(period_s) else 2.0 * math.pi / period_s
    beta_h = 2.0 * math.pi * waves_h / n_joints
    beta_v = 2.0 * math.pi * waves_v / n_joints
    table = np.empty((n_steps, n_joints, 2), dtype=np.float64)
    table[..., 0] = offset_h + amp_h * np.sin(omega * t - beta_h * j)
    table[..., 1] = amp_v * np.sin(omega * t - beta_v * j + phase_v)
    lim = snake.joint_limit_rad
    return np.clip(table, -lim, lim).astype(np.float32)


def sidewinding(
    snake: SnakeConfig,
    waves: float = 1.0,
    period_s: float = 1.0,
    amp_h: float = 0.3,
    amp_v: float = 0.3,
    steps: int | None = None,
) -> np.ndarray:
    """Serpenoid sidewinding: horizontal and vertical travelling waves of the same wave number,
    the vertical a quarter period (pi/2) behind the horizontal one. With ``phase_v = -pi/2``,
    vertical_j(t) = -amp_v cos(omega t - beta j): at a crest of the horizontal wave the vertical
    angle passes zero while it is largest where the horizontal wave crosses zero.
    The snake travels mostly perpendicular to its body axis. Returns ``[steps, n_joints, 2]``.

    Equal amplitudes (the default) bend the body into a helix that rolls sideways (conical
    sidewinding, Gong et al. 2012); in MuJoCo its outcome is reproducible (speed within 10 %,
    heading within 5 deg when the timestep is halved) at 1 to 2 waves. A vertical amplitude of
    half the horizontal one keeps the body upright at 1.5 to 2 waves, but at 0.5 to 1 wave the
    chain rolls over at random moments and the outcome is not reproducible.
    """
    return serpenoid(
        snake,
        amp_h=amp_h,
        amp_v=amp_v,
        waves_h=waves,
        waves_v=waves,
        period_s=period_s,
        phase_v=-0.5 * math.pi,
        steps=steps,
    )


def lateral_undulation(
    snake: SnakeConfig,
    waves: float = 1.0,
    period_s: float = 1.0,
    amp_h: float = 0.5,
    steps: int | None = None,
) -> np.ndarray:
    """Planar serpenoid: a horizontal travelling wave head to tail, no vertical motion.
    It needs anisotropic friction or pushing points to make headway (Hirose 1993); on isotropic
    Coulomb friction it should barely move, which makes it a sensitive cross-check.
    Returns ``[steps, n_joints, 2]``."""
    return serpenoid(
        snake,
        amp_h=amp_h,
        amp_v=0.0,
        waves_h=waves,
        waves_v=0.0,
        period_s=period_s,
        steps=steps,
    )


def rolling(
    snake: SnakeConfig,
    period_s: float = 1.0,
    amp: float = 0.3,
    steps: int | None = None,
) -> np.ndarray:
    """Rolling gait: every joint in phase (beta = 0), vertical a quarter period behind the
    horizontal, so the body bends into an arc whose plane rotates about the chain axis and the
    snake rolls sideways (Tesch et al. 2009). Returns ``[steps, n_joints, 2]``."""
    return serpenoid(
        snake,
        amp_h=amp,
        amp_v=amp,
        waves_h=0.0,
        waves_v=0.0,
        period_s=period_s,
        phase_v=-0.5 * math.pi,
        steps=steps,
    )


def rectilinear(
    snake: SnakeConfig,
    waves: float = 1.5,
    period_s: float = 1.0,
    amp_v: float = 0.4,
    steps: int | None = None,
) -> np.ndarray:
    """Forward-only gait: a vertical travelling wave running tail to head, horizontal angles
    zero, vertical_j(t) = amp_v sin(omega t + beta j). The body stays in the vertical plane
    through its initial axis, so it can only travel along that axis; with the wave running
    forwards the snake moves forwards, head first (MuJoCo: +x at 0.18 m/s; the head-to-tail wave
    goes backwards as fast), the "linear progression" vertical wave of Tesch et al. 2009.
    Returns ``[steps, n_joints, 2]``."""
    return serpenoid(
        snake,
        amp_h=0.0,
        amp_v=amp_v,
        waves_h=0.0,
        waves_v=-waves,
        period_s=period_s,
        steps=steps,
    )


def zero(snake: SnakeConfig, steps: int | None = None) -> np.ndarray:
    """All desired angles zero: the straight chain lies still. Returns ``[steps, n_joints, 2]``."""
    n_steps = snake.n_steps if steps is None else steps
    if n_steps < 1:
        raise ValueError(f"zero: steps must be >= 1, got {n_steps}")
    return np.zeros((n_steps, snake.n_joints, 2), dtype=np.float32)


def mirror(table: np.ndarray) -> np.ndarray:
    """Mirror image of a gait about the vertical plane through the initial body axis:
    horizontal angles negated, vertical unchanged. Any leading shape ``[..., joints, 2]``."""
    out = np.array(table, dtype=np.float32, copy=True)
    out[..., 0] = -out[..., 0]
    return out


def perturbed_copies(tables: np.ndarray, copies: int, noise_rad: float = 1e-3,
                     seed: int = 0) -> np.ndarray:
    """An ensemble of each gait: float32 ``[len(tables) * copies, steps, joints, 2]``, gait-major,
    from ``tables`` ``[gaits, steps, joints, 2]`` (rad). Copy 0 of each gait is exact, the others
    add Gaussian noise of ``noise_rad`` to every angle (seed ``seed``). Chaotic gaits are
    measured by such an ensemble's mean, not by one trajectory."""
    if copies < 1:
        raise ValueError(f"perturbed_copies: copies must be >= 1, got {copies}")
    t = np.repeat(np.asarray(tables, dtype=np.float32), copies, axis=0)
    rng = np.random.default_rng(seed)
    out = (t + rng.normal(0.0, noise_rad, t.shape)).astype(np.float32)
    out[::copies] = t[::copies]
    return out


REFERENCE_GAITS: dict[str, Callable[[SnakeConfig], np.ndarray]] = {
    "zero": zero,
    "sidewinding_w1": partial(sidewinding, waves=1.0),
    "sidewinding_w1.5": partial(sidewinding, waves=1.5),
    "sidewinding_w2": partial(sidewinding, waves=2.0),
    "sidewinding_w1.5_low": partial(sidewinding, waves=1.5, amp_h=0.5, amp_v=0.25),
    "sidewinding_w2_low": partial(sidewinding, waves=2.0, amp_h=0.5, amp_v=0.25),
    "lateral_undulation": lateral_undulation,
    "rolling": rolling,
    "rectilinear": rectilinear,
}
"""Gaits for cross-checking engines and convergence studies: name -> f(snake) -> table of
``[snake.n_steps, snake.n_joints, 2]`` float32 radians. ``_low``: vertical amplitude half the
horizontal one (0.5, 0.25 rad), the body stays upright. MuJoCo reproduces every gait's outcome
when its timestep is halved (0.1 -> 0.05 ms): speed within 10 % and heading within 5 deg,
except the nearly still lateral undulation (13 %, 17 deg); see bench/vs_mujoco.py."""
