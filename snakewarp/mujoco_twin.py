"""The Snakebot of ``snakewarp.snake.SnakeConfig`` rebuilt in MuJoCo, as a trusted reference engine.

Model (``build_mjcf``):

* ``n_segments`` sphere bodies of ``radius_m`` and ``mass_kg`` (solid-sphere inertia), nested as
  a kinematic chain under a free joint on the head; straight along +x with the head (segment 0)
  at the +x end, centre of mass at x = y = 0, resting on the plane z = 0 (centres at z = radius).
* Neighbours are linked by a universal joint at the point where the two spheres touch: two
  hinges in the tail-side body, first about z (the horizontal actuator, ``angles[..., 0]``), then
  about y in the frame the first hinge turned (the vertical actuator, ``angles[..., 1]``).
  A positive horizontal angle turns the tail side counterclockwise seen from above relative to
  the head side; a positive vertical angle raises the tail side. Twist about the chain is
  blocked by construction. Both hinges are limited to ``+-joint_limit_rad``.
* Actuators: ``SnakeConfig`` describes an ODE-style motor, which asks for the joint speed
  ``servo_gain_per_s * (desired - angle)`` and may spend at most ``max_torque_nm`` to get it.
  MuJoCo has no velocity-constraint motor, so each hinge gets a position actuator that is a stiff
  velocity servo in disguise: ``torque = kv * (gain * error - speed)`` = ``kp * error - kv *
  speed`` with ``kp = gain * kv``, clamped by ``forcerange = +-max_torque_nm``, kv in N m s/rad.
  ODE's motor is the limit ``kv -> infinity``. MuJoCo integrates a force-clamped actuator
  explicitly (its implicit integrators drop a saturated actuator's derivative), so ``kv`` is
  bounded by stability: ``kv = 0.5 * I_min / timestep`` by default (``servo_kv``; ``I_min`` is
  one sphere about its joint). The servo is stiffer the smaller the timestep: an arc of 0.2 rad
  per joint held for 2 s ends 88 mm (RMS over sphere distances) off its pose at 1 ms (the speed
  benchmark's step, ``kv = 0.44``), 4.5 mm at 0.1 ms (``kv = 4.4``, the cross-check's step) and
  1.3 mm at 0.05 ms, approaching an ODE motor.
* Contacts: spheres against the plane, against scene boxes and against non-adjacent spheres
  (adjacent ones are parent and child, which MuJoCo filters; explicit ``<exclude>`` pairs make
  this independent of that default). MuJoCo has one friction coefficient where SnakeConfig has
  static and dynamic ones: we use ``friction_dynamic``, since a gait's headway comes mostly
  from sliding contacts; between two spheres ``SnakeConfig.self_friction`` where it is set.
  ``condim=3`` (tangential friction only) by default, as snakewarp's
  freely rolling spheres; with ``rolling_resistance_m > 0``, ``condim=6`` with that length as
  MuJoCo's rolling friction (the same bound: torque <= mu_r times the normal force) and no
  torsional friction. The cone is
  elliptic (isotropic Coulomb, as in snakewarp); contacts are MuJoCo's soft constraints, nearly
  critically damped, so ``restitution`` is not modelled (it is small, 0.1, by default).
* Gravity ``-gravity_m_s2`` along z.

``simulate_mujoco`` drives the model with an angle table (zero-order hold per control step) and
samples the centre of mass; ``mujoco_cpu_steps_per_s`` times one model on one core;
``simulate_mujoco_warp`` runs a whole population on a GPU with MuJoCo Warp (``mujoco_warp``).
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from snakewarp.snake import SnakeConfig

__all__ = [
    "MujocoSnakeOptions",
    "build_mjcf",
    "build_model",
    "evaluate_in_mujoco",
    "mujoco_cpu_steps_per_s",
    "mujoco_warp_seconds_per_trial",
    "servo_kv",
    "simulate_mujoco",
    "simulate_mujoco_warp",
]


@dataclass(frozen=True)
class MujocoSnakeOptions:
    """MuJoCo-only modelling choices that SnakeConfig does not fix.

    servo_kv_nms: velocity gain of the servo (N m s/rad); kp = servo_gain_per_s * servo_kv_nms.
        None picks the stiffest stable one, ``0.5 * I_min / timestep`` with ``I_min = 1.4 m r^2``
        the inertia of one sphere about its joint: MuJoCo integrates a force-clamped actuator
        explicitly, and ``kv * timestep / I_min`` above ~1 makes the servo chatter between the
        torque limits (the chain then hops and rolls over).
    contact_timeconst_s: MuJoCo solref time constant of contacts (s), at least 2 timesteps.
    limit_timeconst_s: the same for the joint limits. MuJoCo's limits are soft constraints:
        its default 0.02 s lets servos and contacts push joints 0.25 rad past them; 0.5 ms
        keeps it to ~6 mrad and ground penetration under 0.4 mm at a 0.1 ms timestep.
    solver_iterations: Newton iterations per step.
    noslip_iterations: MuJoCo's no-slip post-solve iterations per step (0: off, its default).
        MuJoCo's friction is a soft constraint: a contact within the friction cone still creeps
        a little under tangential load; the no-slip pass removes that creep, as a hard static
        friction (snakewarp's, at the position level) has none.
    self_friction: friction coefficient between two spheres of the snake in MuJoCo alone
        (None: the robot's own ``SnakeConfig.self_friction``, and where that is None too the
        same as against the ground and the boxes). MuJoCo combines two geoms' coefficients by their
        maximum, so the spheres get this one and the floor and the boxes ``friction_dynamic``
        explicitly; MuJoCo clamps 0 to 1e-5.
    dead_joints: joints whose two actuators are dead (kp = kv = 0: the joint is limp within its
        limits), as ``simulate(dead_joints=...)`` and a run's ``damage``.
    """

    servo_kv_nms: float | None = None
    contact_timeconst_s: float = 0.0005
    limit_timeconst_s: float = 0.0005
    solver_iterations: int = 50
    noslip_iterations: int = 0
    self_friction: float | None = None
    dead_joints: tuple[int, ...] = ()


def servo_kv(
    snake: SnakeConfig, timestep: float, options: MujocoSnakeOptions = MujocoSnakeOptions()
) -> float:
    """Servo velocity gain (N m s/rad) used by ``build_mjcf`` for this timestep (s)."""
    if options.servo_kv_nms is not None:
        return options.servo_kv_nms
    return 0.5 * 1.4 * snake.mass_kg * snake.radius_m**2 / timestep


def _check_boxes(scene_boxes: np.ndarray | None) -> np.ndarray:
    if scene_boxes is None:
        return np.zeros((0, 2, 3))
    boxes = np.asarray(scene_boxes, dtype=np.float64)
    if boxes.ndim != 3 or boxes.shape[1:] != (2, 3):
        raise ValueError(
            f"snakewarp.mujoco_twin: scene_boxes must be [n_boxes, 2, 3] (min, max corners), "
            f"got shape {boxes.shape}"
        )
    if np.any(boxes[:, 1] <= boxes[:, 0]):
        raise ValueError("snakewarp.mujoco_twin: scene_boxes need max corner > min corner")
    return boxes


def _f(x: float) -> str:
    return f"{x:.9g}"


def build_mjcf(
    snake: SnakeConfig,
    scene_boxes: np.ndarray | None = None,
    timestep: float = 0.001,
    options: MujocoSnakeOptions = MujocoSnakeOptions(),
) -> str:
    """MJCF text of the snake on a ground plane, with optional static boxes.

    scene_boxes: [n_boxes, 2, 3] min and max corners in metres (as ``Scene.boxes``).
    timestep: physics step in seconds. Actuators are ordered joint by joint, horizontal then
    vertical, so ``data.ctrl[:] = angles[step].reshape(-1)`` for one ``[joints, 2]`` row.
    """
    if not timestep > 0:
        raise ValueError(f"snakewarp.mujoco_twin: timestep must be > 0, got {timestep}")
    boxes = _check_boxes(scene_boxes)
    n, r, mu = snake.n_segments, snake.radius_m, snake.friction_dynamic
    self_mu = options.self_friction if options.self_friction is not None else snake.self_friction
    mu_self = mu if self_mu is None else max(self_mu, 1e-5)
    if mu_self > mu:
        raise ValueError("snakewarp.mujoco_twin: self_friction above friction_dynamic cannot "
                         "be modelled (MuJoCo takes the larger of two geoms' coefficients)")
    # the floor's and the boxes' own coefficient, so that a lower one on the spheres acts
    # between spheres only
    ground = f'friction="{_f(mu)} 0 {_f(snake.rolling_resistance_m)}"'

    lim = snake.joint_limit_rad
    kv = servo_kv(snake, timestep, options)
    kp = snake.servo_gain_per_s * kv
    timeconst = max(options.contact_timeconst_s, 2.0 * timestep)
    limit_timeconst = max(options.limit_timeconst_s, 2.0 * timestep)
    head = snake.start_centres_m()[0]  # the physics' starting pose; the others nest at -2r

    lines = [
        '<mujoco model="snakebot">',
        '  <compiler angle="radian" autolimits="true"/>',
        (
            f'  <option timestep="{_f(timestep)}" gravity="0 0 {_f(-snake.gravity_m_s2)}" '
            f'integrator="implicitfast" cone="elliptic" solver="Newton" '
            f'iterations="{options.solver_iterations}" '
            f'noslip_iterations="{options.noslip_iterations}"/>'
        ),
        "  <default>",
        (
            # rolling resistance: MuJoCo's rolling friction (condim 6), a length like ours
            f'    <geom condim="{6 if snake.rolling_resistance_m > 0 else 3}" '
            f'friction="{_f(mu_self)} 0 {_f(snake.rolling_resistance_m)}" '
            f'solref="{_f(timeconst)} 1" contype="1" conaffinity="1"/>'
        ),
        "  </default>",
        "  <worldbody>",
        f'    <geom name="floor" type="plane" size="0 0 1" pos="0 0 0" {ground}/>',
    ]
    for k, (lo, hi) in enumerate(boxes):
        centre = 0.5 * (lo + hi)
        half = 0.5 * (hi - lo)
        lines.append(
            f'    <geom name="box{k}" type="box" pos="{" ".join(map(_f, centre))}" '
            f'size="{" ".join(map(_f, half))}" {ground}/>'
        )
    indent = "    "
    for i in range(n):
        pos = " ".join(map(_f, head)) if i == 0 else f"{_f(-2.0 * r)} 0 0"
        lines.append(f'{indent}<body name="seg{i}" pos="{pos}">')
        indent += "  "
        if i == 0:
            lines.append(f'{indent}<freejoint name="root"/>')
        else:
            j = i - 1
            for axis, tag in (("0 0 1", "h"), ("0 1 0", "v")):
                lines.append(
                    f'{indent}<joint name="j{j}{tag}" type="hinge" pos="{_f(r)} 0 0" '
                    f'axis="{axis}" range="{_f(-lim)} {_f(lim)}" limited="true" '
                    f'solreflimit="{_f(limit_timeconst)} 1"/>'
                )
        lines.append(
            f'{indent}<geom name="sphere{i}" type="sphere" size="{_f(r)}" '
            f'mass="{_f(snake.mass_kg)}"/>'
        )
    for _ in range(n):
        indent = indent[:-2]
        lines.append(f"{indent}</body>")
    lines.append("  </worldbody>")
    lines.append("  <contact>")
    for i in range(n - 1):
        lines.append(f'    <exclude body1="seg{i}" body2="seg{i + 1}"/>')
    lines.append("  </contact>")
    lines.append("  <actuator>")
    for j in range(snake.n_joints):
        for tag in ("h", "v"):
            lines.append(
                f'    <position name="a{j}{tag}" joint="j{j}{tag}" '
                f'kp="{_f(0.0 if j in options.dead_joints else kp)}" '
                f'kv="{_f(0.0 if j in options.dead_joints else kv)}" '
                f'ctrlrange="{_f(-lim)} {_f(lim)}" forcerange="{_f(-snake.max_torque_nm)} '
                f'{_f(snake.max_torque_nm)}"/>'
            )
    lines.append("  </actuator>")
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"


def build_model(
    snake: SnakeConfig,
    scene_boxes: np.ndarray | None = None,
    timestep: float = 0.001,
    options: MujocoSnakeOptions = MujocoSnakeOptions(),
):
    """Compiled ``mujoco.MjModel`` of ``build_mjcf``."""
    import mujoco

    return mujoco.MjModel.from_xml_string(build_mjcf(snake, scene_boxes, timestep, options))


def _substeps(snake: SnakeConfig, timestep: float) -> int:
    nstep = round(snake.dt_control_s / timestep)
    if nstep < 1 or abs(nstep * timestep - snake.dt_control_s) > 1e-9 * snake.dt_control_s + 1e-12:
        raise ValueError(
            f"snakewarp.mujoco_twin: dt_control_s={snake.dt_control_s} is not a whole number of "
            f"timesteps of {timestep} s"
        )
    return nstep


def _check_angles(angles: np.ndarray, snake: SnakeConfig) -> np.ndarray:
    a = np.asarray(angles, dtype=np.float64)
    if a.ndim != 4 or a.shape[2:] != (snake.n_joints, 2):
        raise ValueError(
            f"snakewarp.mujoco_twin: angles must be [pop, steps, {snake.n_joints}, 2], "
            f"got shape {a.shape}"
        )
    # As snakewarp's controller does: non-finite to 0, then clamp to the joint limits.
    a = np.nan_to_num(a, nan=0.0, posinf=0.0, neginf=0.0)
    return np.clip(a, -snake.joint_limit_rad, snake.joint_limit_rad)


def _segment_body_ids(model, snake: SnakeConfig) -> np.ndarray:
    import mujoco

    return np.array(
        [
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"seg{i}")
            for i in range(snake.n_segments)
        ]
    )


def simulate_mujoco(
    angles: np.ndarray,
    snake: SnakeConfig | None = None,
    timestep: float = 0.001,
    scene_boxes: np.ndarray | None = None,
    record: str = "com",
    options: MujocoSnakeOptions = MujocoSnakeOptions(),
    threads: int | None = None,
) -> np.ndarray:
    """Run each individual's angle table in MuJoCo (CPU; the population split over ``threads``
    threads, default one a core, each individual's trial serial).

    angles: [pop, steps, joints, 2] desired angles (rad), each held for ``dt_control_s``.
    Returns the centre of mass [pop, steps + 1, 3] (m), index 0 the initial pose; with
    ``record="segments"`` the sphere centres [pop, steps + 1, n_segments, 3] instead.
    """
    snake = SnakeConfig() if snake is None else snake
    import mujoco

    if record not in ("com", "segments"):
        raise ValueError(
            f"snakewarp.mujoco_twin: record must be 'com' or 'segments', got {record!r}"
        )
    whole = isinstance(threads, (int, np.integer)) and not isinstance(threads, bool)
    if threads is not None and not (whole and threads >= 1):
        raise ValueError(
            f"snakewarp.mujoco_twin: threads must be a whole number >= 1 or None, got {threads!r}"
        )
    a = _check_angles(angles, snake)
    pop, steps = a.shape[:2]
    model = build_model(snake, scene_boxes, timestep, options)
    nstep = _substeps(snake, timestep)
    ids = _segment_body_ids(model, snake)
    segs = np.empty((pop, steps + 1, snake.n_segments, 3))

    def run(first: int, last: int) -> None:  # individuals [first, last) on one MjData
        data = mujoco.MjData(model)
        for p in range(first, last):
            mujoco.mj_resetData(model, data)
            mujoco.mj_kinematics(model, data)
            segs[p, 0] = data.xpos[ids]
            for s in range(steps):
                data.ctrl[:] = a[p, s].reshape(-1)
                mujoco.mj_step(model, data, nstep)
                # mj_step leaves xpos at the start of its last step; bring it up to date.
                mujoco.mj_kinematics(model, data)
                segs[p, s + 1] = data.xpos[ids]

    n = max(1, min(pop, threads or os.cpu_count() or 1))
    bounds = [pop * k // n for k in range(n + 1)]
    if n == 1:
        run(0, pop)
    else:  # mj_step releases the GIL: one MjData per thread, the model shared
        with ThreadPoolExecutor(n) as pool:
            list(pool.map(run, bounds[:-1], bounds[1:]))
    if record == "segments":
        return segs
    return segs.mean(axis=2)  # equal sphere masses


#: MuJoCo's step where a run's gaits are checked (``replay --mujoco``, ``report --mujoco``):
#: the cross-check's (bench/vs_mujoco.py)
CHECK_TIMESTEP_S = 1e-4


def evaluate_in_mujoco(phenotypes: list[str], cfg, timestep: float = CHECK_TIMESTEP_S,
                       ensemble: bool = False) -> dict:
    """The phenotypes' trials in MuJoCo under a run's ``EvolveConfig`` (robot, scene, damage,
    fitness kind): ``{"fitness", "speed_m_s", "heading_deg"}``, float64 arrays [n] (heading of
    the final displacement, degrees from +x). With ``ensemble`` and a run that scored each
    genotype as the mean of ``fitness_replicas`` perturbed trials, also ``"ensemble_fitness"``
    [n]: that mean in MuJoCo, over the same perturbations (``SnakeEvaluator.trials``; the others
    are of the unperturbed trial, replica 0)."""
    try:
        import mujoco  # noqa: F401
    except ImportError:
        raise ImportError("checking gaits in MuJoCo needs the mujoco package: pip install "
                          "'snakewarp[mujoco]'") from None
    from snakewarp.controller import angle_table
    from snakewarp.evaluate import SnakeEvaluator
    from snakewarp.fitness import displacement, fitness, heading_deg

    s = cfg.snake
    ev = SnakeEvaluator.from_config(cfg)
    boxes = ev.scene.boxes
    replicas = cfg.fitness_replicas if ensemble else 1
    tables = ev.trials(list(phenotypes)) if replicas > 1 else angle_table(list(phenotypes), s)
    com = simulate_mujoco(tables, s, timestep=timestep,
                          scene_boxes=boxes if len(boxes) else None,
                          options=MujocoSnakeOptions(dead_joints=tuple(ev.dead_joints)))
    fit = fitness(com, s, cfg.fitness).reshape(-1, replicas)
    com = com[::replicas]  # replica 0 of each: the unperturbed trial
    out = {"fitness": fit[:, 0], "speed_m_s": displacement(com, cfg.fitness) / s.trial_s,
           "heading_deg": heading_deg(com)}
    if replicas > 1:
        out["ensemble_fitness"] = fit.mean(axis=1)
    return out


def mujoco_cpu_steps_per_s(
    snake: SnakeConfig | None = None,
    timestep: float = 0.001,
    n_steps: int = 3000,
    angles: np.ndarray | None = None,
    options: MujocoSnakeOptions = MujocoSnakeOptions(),
) -> float:
    """Physics steps per second of one MuJoCo model on one CPU core (MuJoCo steps one model on
    one thread), driven by ``angles`` [steps, joints, 2] (default: sidewinding) so contacts and
    actuators are active. Times ``n_steps`` mj_step calls after a short warm-up."""
    snake = SnakeConfig() if snake is None else snake
    import mujoco

    if angles is None:
        from snakewarp.gaits import sidewinding

        angles = sidewinding(snake)
    a = _check_angles(np.asarray(angles)[None], snake)[0]
    model = build_model(snake, None, timestep, options)
    data = mujoco.MjData(model)
    nstep = _substeps(snake, timestep)
    mujoco.mj_step(model, data, 10)
    done, s = 0, 0
    t0 = time.perf_counter()
    while done < n_steps:
        data.ctrl[:] = a[s % len(a)].reshape(-1)
        k = min(nstep, n_steps - done)
        mujoco.mj_step(model, data, k)
        done += k
        s += 1
    return n_steps / (time.perf_counter() - t0)


class _MujocoWarpBatch:
    """One MuJoCo Warp model and a population's worth of worlds. On CUDA the physics steps of one
    control step (``nstep`` ``mjw.step`` calls and a kinematics pass) are one captured graph; on
    CPU (MuJoCo Warp's debugging backend, slow) they are launched one by one."""

    def __init__(self, snake, n_worlds, timestep, scene_boxes, device, options, nconmax, njmax):
        import mujoco
        import mujoco_warp as mjw
        import warp as wp

        self.mjw, self.wp = mjw, wp
        self.snake = snake
        self.device = wp.get_device(device)
        self.mjm = build_model(snake, scene_boxes, timestep, options)
        self.mjd = mujoco.MjData(self.mjm)
        mujoco.mj_forward(self.mjm, self.mjd)
        self.nstep = _substeps(snake, timestep)
        self.ids = _segment_body_ids(self.mjm, snake)
        self.n_worlds = n_worlds
        with wp.ScopedDevice(self.device):
            self.m = mjw.put_model(self.mjm)
            self.d = mjw.put_data(self.mjm, self.mjd, nworld=n_worlds, nconmax=nconmax, njmax=njmax)
            self.graph = None
            if self.device.is_cuda:
                with wp.ScopedCapture() as capture:
                    self._control_step()
                self.graph = capture.graph

    def _control_step(self) -> None:
        for _ in range(self.nstep):
            self.mjw.step(self.m, self.d)
        # step() leaves xpos at the start of its last step; bring it up to date.
        self.mjw.kinematics(self.m, self.d)

    def run(self, angles: np.ndarray) -> tuple[np.ndarray, float]:
        """angles [n_worlds, steps, joints, 2] -> (com [n_worlds, steps + 1, 3], seconds)."""
        wp, mjw = self.wp, self.mjw
        a = _check_angles(angles, self.snake).astype(np.float32)
        pop, steps = a.shape[:2]
        if pop != self.n_worlds:
            raise ValueError(f"snakewarp.mujoco_twin: expected {self.n_worlds} worlds, got {pop}")
        com = np.empty((pop, steps + 1, 3))
        with wp.ScopedDevice(self.device):
            mjw.reset_data(self.m, self.d)
            mjw.kinematics(self.m, self.d)
            ctrl = wp.array(np.ascontiguousarray(a.reshape(pop, steps, -1).transpose(1, 0, 2)))
            xpos_dev = wp.zeros((steps + 1, pop, self.mjm.nbody), dtype=wp.vec3)
            wp.synchronize_device(self.device)
            t0 = time.perf_counter()
            wp.copy(xpos_dev[0], self.d.xpos)
            for s in range(steps):
                wp.copy(self.d.ctrl, ctrl[s])
                if self.graph is not None:
                    wp.capture_launch(self.graph)
                else:
                    self._control_step()
                wp.copy(xpos_dev[s + 1], self.d.xpos)
            wp.synchronize_device(self.device)
            seconds = time.perf_counter() - t0
            xpos = xpos_dev.numpy()  # [steps + 1, pop, nbody, 3]
        com[:] = xpos[:, :, self.ids].mean(axis=2).transpose(1, 0, 2)
        return com, seconds


def simulate_mujoco_warp(
    angles: np.ndarray,
    snake: SnakeConfig | None = None,
    timestep: float = 0.001,
    scene_boxes: np.ndarray | None = None,
    device: str = "cuda:0",
    options: MujocoSnakeOptions = MujocoSnakeOptions(),
    nconmax: int = 64,
    njmax: int = 256,
) -> np.ndarray:
    """The population as MuJoCo Warp worlds on a GPU, one world per individual.

    angles: [pop, steps, joints, 2] (rad). Returns com [pop, steps + 1, 3] (m).
    nconmax, njmax: contacts and constraint rows allocated per world.
    """
    snake = SnakeConfig() if snake is None else snake
    angles = np.asarray(angles)
    batch = _MujocoWarpBatch(
        snake, angles.shape[0], timestep, scene_boxes, device, options, nconmax, njmax
    )
    com, _ = batch.run(angles)
    return com


def mujoco_warp_seconds_per_trial(
    angles: np.ndarray,
    snake: SnakeConfig | None = None,
    timestep: float = 0.001,
    device: str = "cuda:0",
    options: MujocoSnakeOptions = MujocoSnakeOptions(),
    nconmax: int = 64,
    njmax: int = 256,
    repeats: int = 2,
) -> float:
    """Wall seconds of one trial of the whole population in MuJoCo Warp, compile and graph
    capture excluded (best of ``repeats``). angles: [pop, steps, joints, 2]."""
    snake = SnakeConfig() if snake is None else snake
    angles = np.asarray(angles)
    batch = _MujocoWarpBatch(
        snake, angles.shape[0], timestep, None, device, options, nconmax, njmax
    )
    return min(batch.run(angles)[1] for _ in range(repeats))
