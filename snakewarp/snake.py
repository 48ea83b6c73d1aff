"""The Snakebot's static description: a chain of identical spheres linked by 2-DoF actuated joints.

Defaults describe a robot of plausible size and strength (the paper gives no numbers):

* 15 spheres of radius 0.05 m (a 10 cm cross-section, body length 1.5 m) and mass 0.25 kg each
  (density ~480 kg/m^3, a hollow shell with servos inside), 3.75 kg in all;
* joint limits of +-pi/4 on both axes, the usual range of hobby-servo snake robots;
* position servos in the manner of ODE's joint motors: each actuator drives its joint angle
  towards the desired one, saturating at ``max_torque_nm``; 2 N m lifts about three segments
  straight out (3 x 0.25 kg x 9.81 m/s^2 x ~0.2 m lever), enough to raise a loop off the ground
  for sidewinding, not enough to hold the whole body up as a rigid beam;
* rubber-on-floor Coulomb friction (static 0.8 > dynamic 0.6) and little bounce;
* 20 physics substeps per 50 ms control step (2.5 ms): from 20 to 40 the reference gaits'
  16-copy means move by 0-8 %, the two chaotic sidewinders' by 16 and 20 %; no count up to 320
  meets the 5 % doubling rule for every gait, nor does MuJoCo above 0.1 ms, and at 2.5 ms the
  gaits are as close to MuJoCo's at 0.05 ms as MuJoCo's own at 0.25-0.5 ms (the median gait).
  ``substeps=80`` for results that must not depend on the step, at 4x the time (bench/substeps.py;
  snakewarp/physics/README.md, "Substep convergence"). Gaits that press segments against each
  other are not converged at 20: self-contact friction creeps under the servos there (no
  reference gait touches itself), and Fig. 5's best-of-run gaits run at a median 0.243 m/s at
  20 substeps, 0.072 at 80, 0.054 at 320 (MuJoCo 0.082; physics README, "Self-contact friction
  creeps at the default step");
* at most 12 active-set sweeps of the joint solve per substep (``solver_sweeps``; 3.5 are used
  on average);
* servos without a speed limit: constant desired poses settle without one (all but 2 of the
  260 test poses at rest by the end of the trial; snakewarp/physics/README.md, "Energy");
* ``rolling_resistance_m`` (rolling friction of the contacts, MuJoCo's definition): see its
  field and snakewarp/physics/README.md, "Rolling resistance";
* ``self_friction`` (between two segments; None: as against the ground): see its field;
* ``self_static_friction`` (sticking self contacts held at the position level): see its field.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator


class SnakeConfig(BaseModel):
    """Morphology, actuation, contact and timing of the simulated Snakebot (SI units)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    n_segments: int = Field(15, ge=2, le=64, description="number of spheres in the chain")
    radius_m: float = Field(0.05, gt=0, description="sphere radius")
    mass_kg: float = Field(0.25, gt=0, description="mass of one sphere")
    joint_limit_rad: float = Field(
        math.pi / 4, gt=0, lt=math.pi / 2, description="hard limit |angle| of both joint axes"
    )
    max_torque_nm: float = Field(2.0, gt=0, description="actuator torque limit (ODE fMax)")
    servo_gain_per_s: float = Field(
        20.0, gt=0, description="servo: desired joint speed = gain * angle error (ODE-style motor)"
    )
    friction_static: float = Field(0.8, ge=0, description="Coulomb static coefficient")
    friction_dynamic: float = Field(0.6, ge=0, description="Coulomb dynamic coefficient")
    self_friction: float | None = Field(
        None, ge=0,
        description="Coulomb coefficient between two segments of the snake, static and dynamic "
        "alike (MuJoCo's single coefficient); None, the default: friction_static and "
        "friction_dynamic, as against the ground and the boxes. 0 makes self contacts "
        "frictionless, to tell which gaits use that friction (bench/vs_mujoco.py "
        "--self-friction): at the default 20 substeps self contacts creep under the servos, "
        "snakewarp/physics/README.md, \"Self-contact friction creeps at the default step\"")
    self_static_friction: bool = Field(
        True,
        description="hold sticking self contacts at the position level (XPBD's static "
        "friction: the contact points' slip over a substep undone within the static cone), so "
        "that friction between segments creeps less at the default step, as far as the turn "
        "keeps the joints within 20 mrad of their limits: the upright arc 0.049 m/s at 20 "
        "substeps (0.138 without, MuJoCo 0.014), six gaits evolved in Fig. 5 median 1.60x "
        "MuJoCo's speed (6.48x without); every adversary run against it within the bounds. The "
        "default since the twentieth session (runs stored before it resume without it); "
        "physics README, \"Holding self contacts at the position level\"")
    restitution: float = Field(0.1, ge=0, le=1, description="normal restitution of contacts")
    rolling_resistance_m: float = Field(
        0.0, ge=0, le=0.01,
        description="rolling resistance length mu_r (m, MuJoCo's rolling friction): a contact "
        "resists the relative rolling of its spheres with a torque of at most mu_r times its "
        "normal force. 0, the default, is the paper's rigid spheres, which roll freely (ODE "
        "without rolling friction); hard shells on a floor are of order 1e-4 m")
    gravity_m_s2: float = Field(9.81, ge=0, description="gravity magnitude, along -z")
    dt_control_s: float = Field(0.05, gt=0, description="control step: desired angles change")
    n_steps: int = Field(180, ge=1, description="control steps in a trial")
    substeps: int = Field(
        20, ge=1, le=1000, description="physics substeps per control step (2.5 ms steps)"
    )
    solver_sweeps: int = Field(
        12, ge=1, le=64,
        description="most active-set sweeps of the joint solve per substep. The motor rows flip "
        "between saturated and tracking for a few sweeps (3.5 a substep on average); 12 settle "
        "practically every substep (reference gaits within 0.1 % of the fitness of 48 sweeps "
        "over 2 s, servos over their torque limit in 0.00-0.01 % of servo-substeps), 6 leave "
        "one of the nine reference gaits 6.5 % off, 4 one 38 %, 3 one 2.5x "
        "(test_servos_keep_to_their_torque_limit_and_the_solve_settles); at 3 one of the "
        "physics tests' 64 extreme tables ran away (bench/servo_torque.py)",
    )
    fast_math: bool = Field(
        True,
        description="on a GPU, compile the physics with approximate division, square root and "
        "transcendentals (Warp's fast_math): on an H200 (twenty-second session) 1.17x faster "
        "at 200 snakes, 1.34x at 2,000, 1.06x at 20,000, Fig. 5 in 68.7 s against 81.0 s. Its "
        "agreement with the CPU, each distinct table of 2,000 random genotypes counted once "
        "(bench/cpu_vs_cuda.py): rank correlation 0.850 and 68.3 % within 5 %, the precise "
        "build's 0.843 and 69.8 % (physics README, \"The fast_math build and the joint "
        "stops\"). False: the precise build, as close to the CPU as float order allows. The "
        "CPU always computes precisely",
    )

    @property
    def self_mu_s(self) -> float:
        """Static Coulomb coefficient between two segments (``self_friction`` or the ground's)."""
        return self.friction_static if self.self_friction is None else self.self_friction

    @property
    def self_mu_d(self) -> float:
        """Dynamic Coulomb coefficient between two segments (``self_friction`` or the ground's)."""
        return self.friction_dynamic if self.self_friction is None else self.self_friction

    @model_validator(mode="after")
    def _dynamic_not_above_static(self) -> SnakeConfig:
        if self.friction_dynamic > self.friction_static:
            raise ValueError("friction_dynamic must not exceed friction_static")
        return self

    @property
    def n_joints(self) -> int:
        """Joints between neighbouring segments (n_segments - 1)."""
        return self.n_segments - 1

    @property
    def body_length_m(self) -> float:
        """Length of the straight chain, tip to tip (n_segments diameters)."""
        return 2.0 * self.radius_m * self.n_segments

    def start_centres_m(self, drop_height_m: float = 0.0) -> np.ndarray:
        """float64 [n_segments, 3]: the sphere centres of the starting pose (m), as the physics
        places them: straight along +x, head (segment 0) at +x, centre of mass at x = y = 0,
        resting on the ground z = 0, lifted by ``drop_height_m``."""
        x = (0.5 * (self.n_segments - 1) - np.arange(self.n_segments)) * 2.0 * self.radius_m
        return np.stack([x, np.zeros_like(x), np.full_like(x, self.radius_m + drop_height_m)], 1)

    @property
    def trial_s(self) -> float:
        """Trial duration in seconds (n_steps * dt_control_s)."""
        return self.n_steps * self.dt_control_s

    @property
    def dt_substep_s(self) -> float:
        """Physics time step in seconds."""
        return self.dt_control_s / self.substeps
