"""Evidence that the Warp sphere-chain physics is right (issue 3), on the CPU backend.

Trials are short (20-60 control steps) where the property allows it; tolerances are the ones
stated in snakewarp/physics/README.md (snakewarp/physics/tolerances.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from snakewarp import gaits
from snakewarp.fitness import fitness
from snakewarp.physics import simulate
from snakewarp.physics.tolerances import (
    GAIT_JOINT_EXCESS_RAD,
    JOINT_EXCESS_RAD,
    MAX_ENERGY_J,
    MAX_SPEED_M_S,
    PENETRATION_M,
)
from snakewarp.scene import Scene
from snakewarp.snake import SnakeConfig


def _extreme_tables(snake: SnakeConfig, rng: np.random.Generator, n: int) -> np.ndarray:
    """Random, bang-bang, high-frequency bang-bang and out-of-range/NaN tables, in turn."""
    lim, steps, joints = snake.joint_limit_rad, snake.n_steps, snake.n_joints
    t = np.arange(steps)[:, None, None] * snake.dt_control_s
    out = []
    for k in range(n):
        kind = k % 4
        if kind == 0:
            tab = rng.uniform(-lim, lim, (steps, joints, 2))
        elif kind == 1:
            tab = lim * np.sign(rng.uniform(-1, 1, (steps, joints, 2)))
        elif kind == 2:
            freq = rng.uniform(2.0, 10.0)  # up to the 10 Hz Nyquist rate of the 50 ms control
            phase = rng.uniform(0, 2 * np.pi, (joints, 2))
            tab = lim * np.sign(np.sin(2 * np.pi * freq * t + phase))
        else:
            tab = rng.uniform(-5.0, 5.0, (steps, joints, 2))
            tab[rng.random(tab.shape) < 0.05] = np.nan
            tab[rng.random(tab.shape) < 0.02] = np.inf
        out.append(tab)
    return np.stack(out).astype(np.float32)


def _sidewinding(snake: SnakeConfig, waves: float, steps: int | None = None) -> np.ndarray:
    """Upright serpenoid sidewinding (0.5 rad horizontal, 0.25 rad vertical, 1 s period)."""
    return gaits.sidewinding(snake, waves=waves, period_s=1.0, amp_h=0.5, amp_v=0.25, steps=steps)


def _fitness(rollout, snake: SnakeConfig) -> np.ndarray:
    d = rollout.com[:, -1, :2] - rollout.com[:, 0, :2]
    return 100.0 * np.linalg.norm(d, axis=1) / (2.0 * snake.body_length_m)


def test_zero_angles_lie_still_for_the_whole_trial():
    snake = SnakeConfig()
    r = simulate(gaits.zero(snake)[None], snake)
    assert r.com.shape == (1, snake.n_steps + 1, 3)
    np.testing.assert_allclose(r.com[0, 0], [0.0, 0.0, snake.radius_m], atol=1e-6)
    drift = np.linalg.norm(r.com[0] - r.com[0, 0], axis=1).max()
    assert drift < 1e-3


def test_initial_pose_is_straight_along_x_head_at_plus_x():
    snake = SnakeConfig(n_steps=1)
    r = simulate(gaits.zero(snake, steps=1)[None], snake, record="segments")
    seg = r.segments[0, 0]
    assert seg.shape == (snake.n_segments, 3)
    assert np.all(np.diff(seg[:, 0]) < 0)  # head (segment 0) at the +x end
    np.testing.assert_allclose(np.diff(seg[:, 0]), -2 * snake.radius_m, atol=1e-6)
    np.testing.assert_allclose(seg[:, 1:], [[0.0, snake.radius_m]] * snake.n_segments, atol=1e-6)


def test_dropped_limp_spheres_come_to_rest_at_their_radius():
    snake = SnakeConfig(n_segments=2, n_steps=40)
    r = simulate(
        np.zeros((1, 40, 1, 2), np.float32),
        snake,
        record="segments",
        dead_joints=(0,),
        drop_height_m=0.3,
    )
    z = r.segments[0, :, :, 2]
    assert z[0].min() > 0.3  # it really started in the air
    np.testing.assert_allclose(z[-1], snake.radius_m, atol=1e-3)
    assert np.abs(np.diff(z[-5:], axis=0)).max() < 1e-4  # at rest, not bouncing


def test_chain_dropped_onto_a_box_rests_on_its_top():
    snake = SnakeConfig(n_steps=40)
    top = 0.1
    box = Scene("slab", np.array([[[-2.0, -1.0, 0.0], [2.0, 1.0, top]]]))
    r = simulate(
        gaits.zero(snake, steps=40)[None],
        snake,
        scene=box,
        record="segments",
        dead_joints=tuple(range(snake.n_joints)),
        drop_height_m=0.2,
        audit=True,
    )
    np.testing.assert_allclose(r.segments[0, -1, :, 2], top + snake.radius_m, atol=1e-3)
    assert r.max_penetration_m[0] < PENETRATION_M


@pytest.mark.parametrize("scene_name", ["flat", "challenging", "pen", "pile", "tunnel"])
def test_nothing_penetrates_beyond_tolerance_in_motion(scene_name):
    snake = SnakeConfig(n_steps=60)
    tab = np.stack(
        [
            _sidewinding(snake, 1.5, steps=60),
            gaits.rolling(snake, steps=60),
            gaits.rectilinear(snake, steps=60),
        ]
    )
    scene = Scene.by_name(scene_name, snake, seed=0)
    r = simulate(tab, snake, scene=scene, audit=True)  # the worst of every substep
    assert np.all(r.max_penetration_m < PENETRATION_M), r.max_penetration_m


#: Gaits evolved by ``bench/adversary.py --harm overlap`` (55a4f52, runs 1 and 2): the joints
#: drove a sphere 6.02 and 5.64 mm into the ground within one substep. Since the joint stops
#: (``joint_stops``) the first reaches 1.8 mm without the catch, the second still 5.1 mm
DEEP_PHENOTYPES = (
    "(/ (sin (/ (sin time) (sin (sin (nop 1.5708))))) (sin 0.5)) ; (/ (sin time) (sin (sin 0.5)))",
    "(- time time) ; (+ (sin (nop (+ time time))) (nop (cos (+ time time))))",
)


def test_no_sphere_ends_a_substep_deeper_in_the_ground_than_the_catch():
    """A sphere the joint solve drives into the ground within a substep, after that substep's
    contact pass, is lifted back to the ground catch's depth (2.5 mm) before the velocities:
    without it the second evolved gait and one extreme table end a substep 5.1 and 3.6 mm deep
    (6.0 and 5.1 mm before the joint stops)."""
    from snakewarp.controller import angle_table
    from snakewarp.physics._kernels import CATCH_DEPTH

    snake = SnakeConfig()
    catch = snake.radius_m * CATCH_DEPTH
    r = simulate(angle_table(list(DEEP_PHENOTYPES), snake), snake, audit=True)
    short = SnakeConfig(n_steps=30)
    table = _extreme_tables(short, np.random.default_rng(10), 1024)[609:610]
    t = simulate(table, short, audit=True)
    depth = np.concatenate([r.max_penetration_m, t.max_penetration_m])
    assert np.all(depth < catch + 1e-6), depth
    caught = depth[1:]  # those the catch stops
    assert np.all(caught > 0.9 * catch), depth


def test_coiling_snake_does_not_pass_through_itself():
    snake = SnakeConfig(n_steps=30)
    tab = np.zeros((1, 30, snake.n_joints, 2), np.float32)
    tab[..., 0] = snake.joint_limit_rad  # 14 x 45 degrees: the chain must overlap itself
    r = simulate(tab, snake, record="segments", audit=True)
    seg = r.segments[0, -1]
    d = np.linalg.norm(seg[:, None] - seg[None], axis=-1)
    i, k = np.triu_indices(snake.n_segments, 3)
    assert d[i, k].min() > 2 * snake.radius_m - PENETRATION_M
    assert r.max_penetration_m[0] < PENETRATION_M


def test_joint_angles_stay_within_limits():
    snake = SnakeConfig(n_steps=40)
    ref = np.stack([g(snake)[:40] for g in gaits.REFERENCE_GAITS.values()])
    r = simulate(ref, snake, audit=True)  # the worst of every substep
    assert r.max_joint_excess_rad.max() < GAIT_JOINT_EXCESS_RAD
    rng = np.random.default_rng(1)
    r = simulate(_extreme_tables(snake, rng, 16), snake, audit=True)
    assert r.max_joint_excess_rad.max() < JOINT_EXCESS_RAD
    limp = simulate(ref[:2], snake, dead_joints=tuple(range(snake.n_joints)), drop_height_m=0.5,
                    audit=True)
    assert limp.max_joint_excess_rad.max() < JOINT_EXCESS_RAD


def test_servos_keep_to_their_torque_limit_and_the_solve_settles():
    """A servo's impulse is capped at max_torque * h by the joint solve's active set, whose motor
    rows flip between saturated and tracking for a few sweeps. At the default 12 sweeps it
    settles in practically every substep: the servos keep to their limit and the reference gaits
    move as with 48 sweeps (within 0.1 %). A cap of 3 leaves it unsettled in 1-4 % of
    servo-substeps, which moves the fitness of sidewinding_w1.5 and lateral undulation by 20 %
    in these 2 s (lateral undulation's by 2.5x before the joint stops). Holding still needs far
    less than full torque; limp joints have no servo."""
    snake = SnakeConfig(n_steps=40)
    ref = np.stack([g(snake)[:40] for g in gaits.REFERENCE_GAITS.values()])
    r = simulate(ref, snake)
    assert r.over_torque_share.max() < 0.002
    assert r.max_torque_ratio.max() >= 1.0  # the gaits do saturate their servos
    still = simulate(gaits.zero(snake, steps=40)[None], snake)
    assert still.max_torque_ratio[0] < 0.05 and still.over_torque_share[0] == 0.0
    limp = simulate(ref[:1], snake, dead_joints=tuple(range(snake.n_joints)))
    assert limp.max_torque_ratio[0] == 0.0 and limp.over_torque_share[0] == 0.0
    tight = fitness(simulate(ref, snake.model_copy(update={"solver_sweeps": 48})).com, snake)

    def change(rollout):
        return np.abs(fitness(rollout.com, snake) - tight) / np.maximum(tight, 1.0)

    assert change(r).max() < 0.05, change(r)
    capped = simulate(ref, snake.model_copy(update={"solver_sweeps": 3}))
    assert capped.over_torque_share.mean() > 4 * r.over_torque_share.mean()
    assert change(capped).max() > 0.1  # so the comparison above can fail


def test_passive_chain_dropped_from_a_height_gains_no_energy():
    snake = SnakeConfig(n_steps=40)
    tab = gaits.zero(snake, steps=40)[None]
    for scene in (Scene.flat(), Scene.pen(snake), Scene.challenging(snake, 0)):
        r = simulate(
            tab, snake, scene=scene, dead_joints=tuple(range(snake.n_joints)), drop_height_m=0.5
        )
        e = r.energy_j[0]
        assert np.all(e[1:] <= e[0] * 1.005), (scene.name, e.max(), e[0])
        assert e[-1] < e[0]  # the impact dissipated energy


def test_mirror_gait_gives_mirror_motion():
    snake = SnakeConfig(n_steps=60)
    tab = np.stack(
        [
            _sidewinding(snake, 1.5, steps=60),
            gaits.serpenoid(
                snake,
                amp_h=0.4,
                amp_v=0.2,
                waves_h=1.0,
                waves_v=2.0,
                period_s=0.8,
                phase_v=0.3,
                offset_h=0.1,
                steps=60,
            ),
        ]
    )
    r = simulate(np.concatenate([tab, gaits.mirror(tab)]), snake, record="segments")
    a, b = r.segments[:2], r.segments[2:].copy()
    b[..., 1] *= -1.0
    np.testing.assert_allclose(a, b, atol=1e-4)
    assert np.abs(a[..., 1]).max() > 0.05  # the motion is not trivially symmetric


def test_no_nan_or_runaway_for_random_and_extreme_tables():
    snake = SnakeConfig(n_steps=30)
    rng = np.random.default_rng(2)
    r = simulate(_extreme_tables(snake, rng, 1024), snake, audit=True)  # worst of every substep
    assert np.isfinite(r.com).all() and np.isfinite(r.energy_j).all()
    assert r.max_speed_m_s.max() < MAX_SPEED_M_S
    assert r.energy_j.max() < MAX_ENERGY_J
    assert r.max_penetration_m.max() < PENETRATION_M


def test_bang_bang_at_the_control_rate_does_not_run_away():
    """High-frequency bang-bang tables flip every saturated servo at a control step. Warm-
    starting the active set there from the last substep's saturation let 2 of these 512 run
    away (up to 741 m/s; 1 with the earlier one-sided factorisation); the servos now start
    unsaturated whenever the desired angles change."""
    snake = SnakeConfig(n_steps=30)
    tab = np.concatenate([_extreme_tables(snake, np.random.default_rng(seed), 1024)[2::4]
                          for seed in (2, 3)])
    r = simulate(tab, snake, audit=True)
    assert r.max_speed_m_s.max() < MAX_SPEED_M_S
    assert r.energy_j.max() < MAX_ENERGY_J


def test_extreme_tables_in_obstacle_scene_stay_finite():
    snake = SnakeConfig(n_steps=30)
    rng = np.random.default_rng(3)
    r = simulate(_extreme_tables(snake, rng, 64), snake, scene=Scene.pile(snake, 0), audit=True)
    assert np.isfinite(r.com).all()
    assert r.max_speed_m_s.max() < MAX_SPEED_M_S


def test_the_audit_checks_every_substep_and_changes_nothing_else(monkeypatch):
    """``audit=True`` takes the diagnostics at the end of every substep: the same trajectories
    bit for bit, and worsts at least those of the control-step samples, worse for some of
    these extreme tables (between two samples); 4 lanes a snake audit the same."""
    import warp as wp

    snake = SnakeConfig(n_steps=20)
    tab = _extreme_tables(snake, np.random.default_rng(4), 16)
    a, b = simulate(tab, snake), simulate(tab, snake, audit=True)
    for f in ("com", "energy_j", "max_torque_ratio", "over_torque_share"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    diagnostics = ("max_penetration_m", "max_joint_excess_rad", "max_speed_m_s")
    for f in diagnostics:
        assert np.all(getattr(b, f) >= getattr(a, f)), f
        assert np.any(getattr(b, f) > getattr(a, f)), f
    monkeypatch.setattr(wp.config, "enable_cpu_blocks", True)
    shared = simulate(tab[:4], snake, audit=True, lanes=4)
    for f in ("com", *diagnostics):
        np.testing.assert_array_equal(getattr(shared, f), getattr(b, f)[:4], err_msg=f)


def test_same_inputs_give_bit_identical_output_on_any_thread_split():
    snake = SnakeConfig(n_steps=30)
    rng = np.random.default_rng(4)
    tab = _extreme_tables(snake, rng, 7)
    r1 = simulate(tab, snake, record="segments", threads=1)
    r2 = simulate(tab, snake, record="segments", threads=2)
    r3 = simulate(tab, snake, record="segments", threads=3)
    assert np.array_equal(r1.segments, r2.segments)
    assert np.array_equal(r1.segments, r3.segments)
    assert np.array_equal(r1.com, simulate(tab, snake).com)
    # one snake alone gives the same as inside a population
    assert np.array_equal(simulate(tab[3:4], snake).com[0], r1.com[3])


@pytest.mark.parametrize("waves", [1.5, 2.0])
def test_sidewinding_travels_mostly_sideways(waves):
    snake = SnakeConfig()
    r = simulate(_sidewinding(snake, waves)[None], snake)
    d = r.com[0, -1, :2] - r.com[0, 0, :2]
    assert abs(d[1]) > 2.0 * abs(d[0]), d  # within ~27 degrees of the body's normal
    assert _fitness(r, snake)[0] > 30.0


def test_snake_with_all_actuators_dead_does_not_travel():
    snake = SnakeConfig()
    r = simulate(_sidewinding(snake, 1.5)[None], snake, dead_joints=tuple(range(snake.n_joints)))
    d = np.linalg.norm(r.com[0] - r.com[0, 0], axis=1).max()
    assert d < 0.01


def test_damage_slows_the_snake():
    snake = SnakeConfig(n_steps=80)
    tab = _sidewinding(snake, 1.5, steps=80)[None]
    healthy = _fitness(simulate(tab, snake), snake)[0]
    damaged = _fitness(simulate(tab, snake, dead_joints=(1, 3, 5, 7, 9, 11, 13)), snake)[0]
    assert damaged < healthy


def test_stronger_servos_lift_more_segments():
    """Statics: a 2 N m servo holds at most ~4 spheres straight out (0.12 N m * k^2)."""
    snake = SnakeConfig(n_steps=30)
    tab = np.zeros((2, 30, snake.n_joints, 2), np.float32)
    tab[0, :, :2, 1] = 0.6
    tab[1, :, :8, 1] = 0.6
    r = simulate(tab, snake, record="segments")
    head = r.segments[:, -1, 0, 2]
    expected = snake.radius_m * (1 + 2 * math.sin(0.6) + math.sin(1.2))  # rigid 2-joint lift
    assert abs(head[0] - expected) < 0.005
    assert head[1] < 0.5  # 8 lifted joints are beyond the torque limit: no 1 m tall tower


def test_api_shapes_and_errors():
    snake = SnakeConfig(n_steps=5)
    tab = np.zeros((3, 5, snake.n_joints, 2), np.float32)
    r = simulate(tab, snake, record="segments")
    assert r.com.shape == (3, 6, 3) and r.com.dtype == np.float32
    assert r.segments.shape == (3, 6, snake.n_segments, 3)
    assert r.energy_j.shape == (3, 6)
    assert simulate(tab, snake).segments is None
    with pytest.raises(ValueError, match="shape"):
        simulate(tab[:, :, :3], snake)
    with pytest.raises(ValueError, match="dead joint"):
        simulate(tab, snake, dead_joints=(snake.n_joints,))
    with pytest.raises(ValueError, match="record"):
        simulate(tab, snake, record="everything")
    for height in (-0.01, float("nan"), float("inf")):  # in the ground, or nowhere
        with pytest.raises(ValueError, match="drop_height_m"):
            simulate(tab, snake, drop_height_m=height)
    for threads in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="threads"):
            simulate(tab, snake, threads=threads)


def test_gpu_scratch_layout_gives_the_same_result(monkeypatch):
    """Large CUDA blocks store scratch rows interleaved for coalescing; that layout must agree."""
    import snakewarp.physics._simulate as sim

    snake = SnakeConfig(n_steps=20)
    tab = _extreme_tables(snake, np.random.default_rng(5), 4)
    contiguous = simulate(tab, snake, scene=Scene.pile(snake, 0), record="segments")
    monkeypatch.setattr(sim, "_LAYOUT", "interleaved")
    transposed = simulate(tab, snake, scene=Scene.pile(snake, 0), record="segments")
    assert np.array_equal(contiguous.segments, transposed.segments)


def test_the_gpu_builds_give_the_cpu_result(monkeypatch):
    """The kernel variants that give the same bits by construction, run on the CPU against its
    own build: the masked blocks stored by the terms phase for the recursion instead of made
    where it reads them (``simulate_kernel(store_masked=True)``, ``_MASKED``; the same
    operations on the same values), and the kernels ``simulate`` builds for a GPU
    (``kernel_options``: the 3x3 blocks padded to 3x4, which GPUs read as three 16-byte words;
    the Gram products not carried from joint to joint; the spheres' impulses in the step not
    kept from its check for the update; every entry of the Gram blocks made, read or not; the
    masks' products made where they are 1; with one thread a snake the loads prefetched, whose
    indices the CPU build checks; with several the masked blocks stored), with the lean
    addresses (``INDEXING``) and with Warp's own indexing, which a GPU
    launch takes past 4 GiB an array (``lean_index``). Tables that make the held contacts and the active set change in every sweep (bang-bang, random,
    non-finite; boxes; a dead joint)."""
    import snakewarp.physics._simulate as sim

    snake = SnakeConfig(n_steps=20)
    tab = _extreme_tables(snake, np.random.default_rng(7), 4)
    scene = Scene.challenging(snake, 0)

    def run():
        return simulate(tab, snake, scene=scene, record="segments", dead_joints=(3,)).segments

    cpu = run()
    with monkeypatch.context() as m:
        m.setattr(sim, "_MASKED", "stored")
        assert np.array_equal(cpu, run())
    options = sim.kernel_options
    with monkeypatch.context() as m:
        m.setattr(sim, "kernel_options", lambda _cpu, lanes: options(False, lanes))
        assert np.array_equal(cpu, run())
        # and with Warp's own indexing, what a GPU launch takes past 4 GiB an array
        m.setattr(sim, "lean_index", lambda _cpu, _arrays: False)
        assert np.array_equal(cpu, run())
    # the default (``_MASKED = "auto"``): stored on GPUs at several threads a snake only
    assert [sim.stores_masked_blocks(on_cpu, lanes) for on_cpu, lanes in
            [(True, 1), (True, 16), (False, 1), (False, 8)]] == [False, False, False, True]
    assert options(True, 1) == {"store_masked": False, "padded": False, "carry_gram": True,
                                "keep_push": True, "skip_unread": True, "skip_ones": True,
                                "prefetch": 0}
    assert options(False, 1) == {"store_masked": False, "padded": True, "carry_gram": False,
                                 "keep_push": False, "skip_unread": False, "skip_ones": False,
                                 "prefetch": 1}
    assert options(False, 8)["store_masked"] and not options(False, 8)["prefetch"]
    assert sim.scratch_bytes(snake, 1, True) == sim.scratch_bytes(snake, 1) + 2 * 14 * 144
    extra = (3 * snake.n_segments + snake.n_joints) * 12  # a fourth float a row
    assert sim.scratch_bytes(snake, 1, padded=True) == sim.scratch_bytes(snake, 1) + extra
    kept = snake.n_segments * (24 + 12)  # a spatial vector and a vec3 a sphere
    assert sim.scratch_bytes(snake, 1, keep_push=False) == sim.scratch_bytes(snake, 1) - kept


def test_masked_blocks_multiply_only_the_servo_rows_and_keep_the_bits():
    """``mask_sym`` and ``masked_coupling`` make only the servo rows' and columns' products
    (rows 4, 5: the attachment and twist rows are never masked), and the CPU's
    ``tracked_diagonal`` and ``tracked_coupling`` none where those masks are all 1: bit for
    bit the blocks with every row and column multiplied by its mask, masked diagonals made
    identity rows."""
    import warp as wp

    from snakewarp.physics import _kernels as k

    @wp.kernel(enable_backward=False)
    def masked(d: wp.array2d(dtype=wp.spatial_matrix), b: wp.array2d(dtype=wp.spatial_matrix),
               m: wp.array2d(dtype=wp.spatial_vector), out: wp.array2d(dtype=wp.spatial_matrix)):
        i = wp.tid()
        out[i, 0] = k.mask_sym(d[i, 1], m[i, 1])
        out[i, 1] = k.masked_coupling(b, m, i, 1)
        out[i, 2] = k.tracked_diagonal(d, m, i, 1)
        out[i, 3] = k.tracked_coupling(b, m, i, 1)

    rng = np.random.default_rng(11)
    n = 32
    d = rng.normal(size=(n, 6, 6)).astype(np.float32)
    d[:, 4, :2] = 0.0  # exact zeros (their signs kept)
    d[:, :2, 5] = -0.0
    b = np.stack([np.zeros_like(d), rng.normal(size=(n, 6, 6)).astype(np.float32)], axis=1)
    m = np.ones((n, 2, 6), np.float32)
    m[:, :, 4:] = rng.integers(0, 2, size=(n, 2, 2))
    m[: n // 4, :, 4:] = 1.0  # both joints' servos tracking: no products in the tracked blocks
    out = wp.zeros((n, 4), dtype=wp.spatial_matrix, device="cpu")
    wp.launch(masked, dim=n, device="cpu", inputs=[
        wp.array(np.stack([np.zeros_like(d), d], axis=1), dtype=wp.spatial_matrix, device="cpu"),
        wp.array(b, dtype=wp.spatial_matrix, device="cpu"),
        wp.array(m, dtype=wp.spatial_vector, device="cpu"), out])
    got = out.numpy()
    sym = d * m[:, 1, :, None] * m[:, 1, None, :]
    eye = np.arange(6)
    sym[:, eye, eye] = (sym[:, eye, eye] * (np.float32(1.0) + np.float32(k.COMPLIANCE))
                        + (np.float32(1.0) - m[:, 1]))
    coupling = b[:, 1] * m[:, 0, :, None] * m[:, 1, None, :]
    assert np.array_equal(got[:, 0].view(np.uint32), sym.view(np.uint32))
    assert np.array_equal(got[:, 1].view(np.uint32), coupling.view(np.uint32))
    assert np.array_equal(got[:, 2].view(np.uint32), sym.view(np.uint32))
    assert np.array_equal(got[:, 3].view(np.uint32), coupling.view(np.uint32))
    assert 0 < np.count_nonzero(m[:, :, 4:] == 0) < m[:, :, 4:].size
    tracking = m[:, :, 4:].reshape(n, 4).all(axis=1)
    assert n // 4 < np.count_nonzero(m[:, 1, 4:].all(axis=1)) and not tracking.all()


def test_gram_blocks_skip_the_zero_products_and_keep_the_bits():
    """``joint_gram`` multiplies by skew matrices without their zeros (``skew_mul``,
    ``mul_skew_t``) and skips the products with ``la`` where it is 0 (no contact sticking): the
    same values as the plain matrix products it replaced, for bodies with and without a
    sticking contact, levers with exact zeros among their components (the straight chain's);
    and the lanes' build, which makes the ``la`` products always."""
    import warp as wp

    from snakewarp.physics import _kernels as k

    @wp.kernel(enable_backward=False)
    def both(r1: wp.array(dtype=wp.vec3), r2: wp.array(dtype=wp.vec3),
             g: wp.array(dtype=wp.mat33), w: wp.array(dtype=wp.mat33),
             out: wp.array2d(dtype=wp.spatial_matrix)):
        i = wp.tid()
        ll = w[3 * i]
        la = w[3 * i + 1]
        aa = w[3 * i + 2]
        g1 = g[2 * i]
        g2 = g[2 * i + 1]
        out[i, 0] = k.joint_gram(r1[i], g1, 1.0, -1.0, r2[i], g2, -1.0, 1.0, ll, la, aa, True)
        out[i, 2] = k.joint_gram(r1[i], g1, 1.0, -1.0, r2[i], g2, -1.0, 1.0, ll, la, aa, False)
        k1 = wp.skew(r1[i])
        k2 = wp.skew(r2[i])
        al = wp.transpose(la)
        m1 = ll - k1 @ al
        m2 = la - k1 @ aa
        m3 = g1 @ al * -1.0
        m4 = g1 @ aa * -1.0
        ref = wp.spatial_matrix()
        blocks = wp.mat33(0.0)
        for q in range(4):
            if q == 0:
                blocks = m1 * -1.0 - m2 @ wp.transpose(k2) * -1.0
            elif q == 1:
                blocks = m2 @ wp.transpose(g2)
            elif q == 2:
                blocks = m3 * -1.0 - m4 @ wp.transpose(k2) * -1.0
            else:
                blocks = m4 @ wp.transpose(g2)
            for a in range(3):
                for b in range(3):
                    ref[3 * (q // 2) + a, 3 * (q % 2) + b] = blocks[a, b]
        out[i, 1] = ref

    rng = np.random.default_rng(3)
    n = 64
    r1 = rng.normal(size=(n, 3)) * 0.025
    r1[::4, 1:] = 0.0  # levers along the chain axis
    r2 = rng.normal(size=(n, 3)) * 0.025
    w = rng.normal(size=(n, 3, 3, 3))
    w[:, 0] = w[:, 0] @ np.swapaxes(w[:, 0], 1, 2)  # symmetric ll, aa
    w[:, 2] = w[:, 2] @ np.swapaxes(w[:, 2], 1, 2)
    w[::2, 1] = 0.0  # half the bodies without a sticking contact: la = 0
    out = wp.zeros((n, 3), dtype=wp.spatial_matrix, device="cpu")
    wp.launch(both, dim=n, device="cpu", inputs=[
        wp.array(r1.astype(np.float32), dtype=wp.vec3, device="cpu"),
        wp.array(r2.astype(np.float32), dtype=wp.vec3, device="cpu"),
        wp.array(rng.normal(size=(2 * n, 3, 3)).astype(np.float32), dtype=wp.mat33, device="cpu"),
        wp.array(w.reshape(3 * n, 3, 3).astype(np.float32), dtype=wp.mat33, device="cpu"),
        out])
    got = out.numpy()
    assert np.array_equal(got[:, 0], got[:, 1]) and np.array_equal(got[:, 2], got[:, 1])
    assert np.count_nonzero(got[:, 0]) > 0.9 * got[:, 0].size


def test_chain_gram_carries_j_w_to_the_next_joint_with_the_same_bits():
    """``chain_gram`` returns J_{j,b} W_{j+1}, which the call for joint j+1 right after it takes
    (``carried``) instead of computing it again for B_{j+1}: the same blocks D_j, B_j as with
    every joint's products computed on its own, for bodies with and without a sticking
    contact. Not ``whole`` (the CPU's inner joints), D_j is the same but for 0 below the
    diagonal of rows 0-3 (``read_rows``), B_j the same; those entries differ from their mirror
    images often enough that dropping them, not mirroring them, is what keeps the bits."""
    import warp as wp

    from snakewarp.physics import _kernels as k

    @wp.kernel(enable_backward=False)
    def grams(ra: wp.array2d(dtype=wp.vec3), rb: wp.array2d(dtype=wp.vec3),
              g: wp.array2d(dtype=wp.mat33), ll: wp.array2d(dtype=wp.mat33),
              la: wp.array2d(dtype=wp.mat33), aa: wp.array2d(dtype=wp.mat33),
              d: wp.array2d(dtype=wp.spatial_matrix), b: wp.array2d(dtype=wp.spatial_matrix),
              n_joints: int):
        s = wp.tid()  # row 0 carries, row 1 computes every product, row 2 carries, not whole
        c1 = wp.mat33(0.0)
        c2 = wp.mat33(0.0)
        c3 = wp.mat33(0.0)
        c4 = wp.mat33(0.0)
        for j in range(n_joints):
            c1, c2, c3, c4 = k.chain_gram(ra, rb, g, ll, la, aa, d, b, s, j, True,
                                          s != 1 and j > 0, s != 2, c1, c2, c3, c4)

    rng = np.random.default_rng(4)
    n_joints = 14

    def rows(shape, scale=1.0):
        one = (rng.normal(size=shape) * scale).astype(np.float32)
        return np.stack([one] * 3)

    w = rng.normal(size=(3, n_joints + 1, 3, 3))
    w[0] = w[0] @ np.swapaxes(w[0], 1, 2)
    w[2] = w[2] @ np.swapaxes(w[2], 1, 2)
    w[1, ::2] = 0.0  # bodies without a sticking contact
    arrays = [wp.array(rows((n_joints, 3), 0.025), dtype=wp.vec3, device="cpu"),
              wp.array(rows((n_joints, 3), 0.025), dtype=wp.vec3, device="cpu"),
              wp.array(rows((n_joints, 3, 3)), dtype=wp.mat33, device="cpu")]
    arrays += [wp.array(np.stack([w[q]] * 3).astype(np.float32), dtype=wp.mat33, device="cpu")
               for q in range(3)]
    d = wp.zeros((3, n_joints), dtype=wp.spatial_matrix, device="cpu")
    b = wp.zeros((3, n_joints), dtype=wp.spatial_matrix, device="cpu")
    wp.launch(grams, dim=3, device="cpu", inputs=[*arrays, d, b, n_joints])
    d, b = d.numpy(), b.numpy()
    assert np.array_equal(d[0], d[1]) and np.array_equal(b[0], b[1])
    assert np.count_nonzero(b[0, 1:]) > 0.9 * b[0, 1:].size
    unread = np.zeros((6, 6), bool)
    unread[:4, :4] = np.tril(np.ones((4, 4), bool), -1)
    assert np.array_equal(b[2], b[0]) and np.all(d[2][:, unread] == 0.0)
    assert np.array_equal(d[2][:, ~unread], d[0][:, ~unread])
    assert np.count_nonzero(d[0][:, unread]) == n_joints * 6
    # D_j is not exactly symmetric in floats (its entries are rounded along different
    # products), so the dropped entries could not be mirrored from the upper triangle
    low, up = d[0][:, unread], np.swapaxes(d[0], 1, 2)[:, unread]
    assert np.mean(low != up) > 0.2  # 36 % here


def test_axis_rotations_give_quat_rotate_bits():
    """``rotate_x``, ``rotate_y``, ``rotate_z`` (q, a): ``wp.quat_rotate`` of ``a`` along one
    axis without the products by the vector's zeros, bit for bit (signed zeros as values), for
    unit levers and the joints' +-radius, random orientations and the straight chain's exact
    ones (identity, quarter turns: exact zeros among the components)."""
    import warp as wp

    from snakewarp.physics import _kernels as k

    @wp.kernel(enable_backward=False)
    def both(q: wp.array(dtype=wp.quat), a: wp.array(dtype=float),
             out: wp.array2d(dtype=wp.vec3)):
        i = wp.tid()
        qi = q[i]
        ai = a[i]
        out[i, 0] = k.rotate_x(qi, ai)
        out[i, 1] = k.rotate_y(qi, ai)
        out[i, 2] = k.rotate_z(qi, ai)
        out[i, 3] = wp.quat_rotate(qi, wp.vec3(ai, 0.0, 0.0))
        out[i, 4] = wp.quat_rotate(qi, wp.vec3(0.0, ai, 0.0))
        out[i, 5] = wp.quat_rotate(qi, wp.vec3(0.0, 0.0, ai))
        # the unit axes as the kernel writes them (a literal 1: its products fold away)
        out[i, 6] = k.rotate_x(qi, 1.0)
        out[i, 7] = k.rotate_y(qi, 1.0)
        out[i, 8] = k.rotate_z(qi, 1.0)

    rng = np.random.default_rng(11)
    n = 256
    q = rng.normal(size=(n, 4))
    h = np.sqrt(0.5)
    q[:8] = [[0, 0, 0, 1], [0, 0, 0, -1], [h, 0, 0, h], [0, h, 0, h], [0, 0, h, h],
             [0, 0, -h, h], [1, 0, 0, 0], [0, 0.6, 0, 0.8]]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    a = np.where(rng.random(n) < 0.5, 1.0, 0.05 * rng.choice([-1.0, 1.0], n))
    a[:8] = 1.0
    out = wp.zeros((n, 9), dtype=wp.vec3, device="cpu")
    wp.launch(both, dim=n, device="cpu", inputs=[
        wp.array(q.astype(np.float32), dtype=wp.quat, device="cpu"),
        wp.array(a.astype(np.float32), dtype=float, device="cpu"), out])
    got = out.numpy()
    assert np.array_equal(got[:, :3], got[:, 3:6])
    unit = a == 1.0
    assert np.array_equal(got[unit, 6:], got[unit, 3:6])
    assert np.count_nonzero(got[:, :3] == 0.0) > 10  # the exact orientations' zeros


@pytest.mark.parametrize("lanes", [2, 16])
def test_lanes_sharing_a_snake_give_bit_identical_results(monkeypatch, lanes):
    """The cooperative kernel (``lanes`` threads per snake) computes every value by
    the same operations as one thread per snake. Warp's CPU blocks run a block's lanes one after
    another between barriers, so a phase that read what another lane had not yet written would
    differ here. Bang-bang, random and non-finite tables in the challenging scene (boxes, walls,
    stairs: held contacts and releases), one actuator dead, and a coil jammed in the tunnel (the
    catch on the walls): every phase of the solver runs."""
    import warp as wp

    from snakewarp.controller import angle_table

    snake = SnakeConfig(n_steps=25)
    extreme = _extreme_tables(snake, np.random.default_rng(11), 4)
    extreme = np.concatenate([extreme, _sidewinding(snake, 1.0, steps=25)[None]])
    jam = angle_table([JAM_ADVERSARY], SnakeConfig(n_steps=35))
    for tab, scene, dead in ((extreme, Scene.challenging(snake, seed=2), (5,)),
                             (jam, Scene.tunnel(snake), ())):
        monkeypatch.setattr(wp.config, "enable_cpu_blocks", False)
        one = simulate(tab, snake, scene=scene, dead_joints=dead, record="segments")
        monkeypatch.setattr(wp.config, "enable_cpu_blocks", True)
        shared = simulate(tab, snake, scene=scene, dead_joints=dead, record="segments",
                          lanes=lanes)
        for field in ("segments", "energy_j", "max_penetration_m", "max_joint_excess_rad",
                      "max_speed_m_s", "max_torque_ratio", "over_torque_share"):
            assert np.array_equal(getattr(one, field), getattr(shared, field)), field
        assert np.isfinite(one.segments).all()


def test_lanes_are_checked(monkeypatch):
    import warp as wp

    tab = np.zeros((1, 2, 14, 2), np.float32)
    monkeypatch.setattr(wp.config, "enable_cpu_blocks", False)
    with pytest.raises(ValueError, match="enable_cpu_blocks"):
        simulate(tab, lanes=4)
    for bad in (0, 3, 64):
        with pytest.raises(ValueError, match="lanes must be one of"):
            simulate(tab, lanes=bad)
    with pytest.raises(ValueError, match="block_dim"):
        simulate(tab, lanes=4, block_dim=2)


@pytest.mark.parametrize(("pop", "sms", "expected"),
                         [(1, 132, (16, 16)), (528, 132, (16, 16)), (529, 132, (8, 32)),
                          (2112, 132, (8, 32)), (2113, 132, (4, 32)), (4000, 132, (4, 32)),
                          (8448, 132, (2, 32)), (8449, 132, (1, 32)), (20000, 132, (1, 160)),
                          (3, 0, (16, 16))])
def test_cuda_launch_shares_warps_once_snakes_outnumber_the_schedulers(pop, sms, expected):
    """A snake has a block (warp) and 16 lanes of its own while each of the 4 schedulers of an
    SM can give one a warp; beyond that snakes share warps, with lanes halving so that the
    launch stays one warp per scheduler."""
    from snakewarp.physics._simulate import cuda_launch

    assert cuda_launch(pop, sms) == expected
    assert cuda_launch(pop, sms, lanes=4)[0] == 4
    assert cuda_launch(500, 132, lanes=4) == (4, 4)
    assert cuda_launch(5000, 132, lanes=4) == (4, 32)


@pytest.mark.parametrize(
    ("pop", "sms", "expected"),
    # the measured best shapes on an H200 (132 SMs): 200 -> 1, 4,000 -> 8, 20,000 -> 152
    [(1, 132, 1), (200, 132, 1), (600, 132, 2), (2000, 132, 4), (3000, 132, 8),
     (4000, 132, 8), (16896, 132, 32), (16897, 132, 160), (20000, 132, 160), (10**6, 132, 256),
     (200, 0, 224)],
)
def test_cuda_block_dim_gives_each_scheduler_one_narrow_warp(pop, sms, expected):
    from snakewarp.physics._simulate import MAX_BLOCK_DIM, SCHEDULERS_PER_SM, cuda_block_dim

    b = cuda_block_dim(pop, sms)
    assert b == expected
    blocks = -(-pop // b)
    if b <= 32:
        assert blocks <= SCHEDULERS_PER_SM * max(sms, 1)  # at most one warp per scheduler
    elif b < MAX_BLOCK_DIM:
        assert blocks <= max(sms, 1)  # no SM gets a second block


def test_block_dim_is_checked():
    with pytest.raises(ValueError, match="block_dim"):
        simulate(np.zeros((1, 2, 14, 2), np.float32), block_dim=0)


@pytest.mark.parametrize(
    ("pop", "cores", "expected"),
    # the host alone while it finishes within the GPU's floor (4 a core), then at least 4 a
    # core or its share of the throughput (132 SMs of 1.5 host cores each)
    [(1, 15, 1), (60, 15, 60), (61, 15, 60), (4000, 15, 282), (20000, 15, 1408),
     (100, 1, 4), (4, 0, 4), (5, 0, 4)],
)
def test_host_share_of_a_hybrid_launch(pop, cores, expected):
    from snakewarp.physics._simulate import host_share

    n = host_share(pop, cores, 132)
    assert n == expected and 0 <= n <= pop


def test_hybrid_launch_joins_both_parts_in_population_order():
    """The GPU part runs in a thread beside the host's; the joined rollout equals one launch
    (here both parts run on the CPU, whose result does not depend on the split)."""
    from snakewarp.physics import _simulate as sim

    snake = SnakeConfig(n_steps=6)
    rng = np.random.default_rng(3)
    a = rng.uniform(-0.8, 0.8, (5, 6, 14, 2)).astype(np.float32)
    whole = simulate(a, snake, record="segments")

    def run(part, device, threads):
        return simulate(part, snake, device=device, record="segments", threads=threads)

    for n_host in (0, 2, 5):
        split = sim._split_launch(run, a, "cpu", 2, n_host)
        for f in ("com", "segments", "energy_j", "max_penetration_m", "max_speed_m_s"):
            np.testing.assert_array_equal(getattr(split, f), getattr(whole, f), err_msg=f)


def test_hybrid_device_is_checked():
    with pytest.raises(ValueError, match="cuda:N\\+cpu"):
        simulate(np.zeros((1, 2, 14, 2), np.float32), device="cpu+cpu")


# Phenotypes that genetic programming found to exploit an earlier solver (it let self contacts
# anchor the chain in space and put static-friction contacts back after the joint solve): they
# flew or slid across the floor with 20-715000 J. [0] bang-bang at the limits, [1] a constant
# pose curling down into the ground, [2] a slowly varying one, [3] a coil, [4] the coiled pose
# with a slow vertical sweep; [1], [3] and [4] hold a constant pose for the last seconds.
EXPLOIT_PHENOTYPES = (
    (
        "(* (* (/ (cos time) (cos 1.5708)) (- (nop 0.4) (nop segment_id))) (cos (cos (sin 3.1416))))"
        " ; (sin (/ (sin (+ 1.9 0.8)) (- (- time) (sin time))))"
    ),
    "(* (nop segment_id) (- 1.5708 1.3)) ; (- (- segment_id) (/ 1.6 1.5708))",
    "(/ 3.1416 (+ (sqrt 0.8) time)) ; (+ (* 3.1416 0.6) (+ (- time) 1.5708))",
    (
        "(- (- (nop (nop 0.5)) (* (- 0.5) (sqr 0.5))) (- (sqr (* segment_id (- (nop (nop 0.5))"
        " (* (- 0.6) (sqr 0.5))))) (cos (/ 1.5708 1.5708)))) ; (nop (sqrt (+ (/ 0.6 (* (- 0.6)"
        " (sqr time))) (* 1.5708 time))))"
    ),
    "segment_id ; (- (+ 1.3 0.9) (+ time 1.1))",
)
#: energy allowed above the initial pose's (J): legitimate gaits peak under ~20 J in all
EXTRA_ENERGY_J = 30.0
#: fitness no exploit may reach (100 = 3 m in 9 s; the fastest reference gait reaches ~150)
EXPLOIT_FITNESS = 120.0
#: centre-of-mass speed over the last second below which a constant pose counts as at rest
REST_M_S = 0.05


def _last_second_speed(rollout, snake: SnakeConfig) -> np.ndarray:
    k = round(1.0 / snake.dt_control_s)
    d = rollout.com[:, -1, :2] - rollout.com[:, -1 - k, :2]
    return np.linalg.norm(d, axis=1) / (k * snake.dt_control_s)


def test_gp_exploit_phenotypes_gain_no_energy_and_do_not_travel():
    from snakewarp.controller import angle_table

    snake = SnakeConfig()
    r = simulate(angle_table(list(EXPLOIT_PHENOTYPES), snake), snake)
    e0 = r.energy_j[:, 0]
    assert np.all(r.energy_j.max(axis=1) < e0 + EXTRA_ENERGY_J), r.energy_j.max(axis=1)
    assert np.all(_fitness(r, snake) < EXPLOIT_FITNESS), _fitness(r, snake)
    assert np.all(r.max_speed_m_s < MAX_SPEED_M_S)
    rest = _last_second_speed(r, snake)[[1, 3, 4]]
    assert np.all(rest < REST_M_S), rest


#: Tables that blew up the solver before its limit rule (c26bdf0) at 20 substeps. The first is
#: the best-of-run gait of an LMS run of the Fig. 5 experiment (an earlier solver scored it
#: 108.7): a chirped coil with every vertical axis driven past its limit. The other two were
#: evolved against the physics by ``bench/adversary.py --harm energy`` (seeds 0 and 3): 1.0e6 J,
#: 1,091 m/s and 5.0e5 J, 831 m/s.
BLOWUP_PHENOTYPES = {
    "fig5 coil": (
        "(sin (+ (cos (* (cos time) (nop segment_id))) (+ (* 1.5708 0.8) 1.5708))) ; (+ (* (cos "
        "(* (cos time) (nop segment_id))) (+ (* 1.5708 0.8) (+ 1.5708 1.5708))) (* (* (sqrt "
        "time) (/ 1.5708 segment_id)) (sin segment_id)))"),
    "adversary 0": (
        "(* (/ (* 0.2 segment_id) (- time 1.5708)) (/ (/ 2.0 time) (/ (/ 2.0 time) segment_id)))"
        " ; (- time 1.5708)"),
    "adversary 3": (
        "(* (sin (/ (* (sin time) time) 1.5708)) (nop time)) ; (/ (* (sin (nop (- 0.0 time))) "
        "(sqrt (- (* (sin (nop (sin time))) time) (sqr 1.5708)))) 1.5708)"),
}


def test_the_tables_that_blew_up_stay_calm():
    """At 20 substeps an unsettled solve once predicted the coil's joint 8 to pass its
    vertical limit; the limit row then pulled the joint 0.63 rad in one substep and the chain
    blew up (2.6e5 J, 724 m/s). A limit row that pulls from afar now lets go, and neither the
    coil nor the two tables evolved to break the solver before the rule gain energy."""
    from snakewarp.controller import angle_table

    snake = SnakeConfig()
    r = simulate(angle_table(list(BLOWUP_PHENOTYPES.values()), snake), snake)
    gained = r.energy_j.max(axis=1) - r.energy_j[:, 0]
    assert np.all(r.max_speed_m_s < MAX_SPEED_M_S) and np.all(gained < EXTRA_ENERGY_J), (
        dict(zip(BLOWUP_PHENOTYPES, zip(r.max_speed_m_s, gained))))


def _constant_limit_poses(snake: SnakeConfig, rng: np.random.Generator, n: int) -> np.ndarray:
    """n constant tables [n, steps, joints, 2], each joint axis at -limit, 0 or +limit; every
    other table has all vertical axes at one limit (curled down into the ground or up over
    itself, alternately), the class that exploited the earlier solver most."""
    lim = snake.joint_limit_rad
    vals = rng.integers(-1, 2, (n, 1, snake.n_joints, 2)) * lim
    curl = np.arange(n) % 2 == 1
    vals[curl, :, :, 1] = np.where(np.arange(n)[curl] % 4 == 1, -lim, lim)[:, None, None]
    return np.broadcast_to(vals, (n, snake.n_steps, snake.n_joints, 2)).astype(np.float32)


#: evolved by ``bench/adversary.py --harm overlap --scene tunnel`` against 8eb40c1 (run 1): 3.1e5 J
TUNNEL_ADVERSARY = (
    "(+ (- (- (+ 1.6 1.5708) (sqr 0.3)) (- (sqrt 1.5708))) (- (sqrt (* time 0.3)) (nop (sqrt "
    "segment_id)))) ; (* (sqr (sin (sqr 1.4))) (* (/ (cos 1.2) (nop segment_id)) (- (+ 1.6 "
    "1.5708) (- time))))")


def test_tables_pressed_into_the_tunnel_walls_stay_calm():
    """The tunnel's walls touch the straight snake from the start, so a curl presses the chain
    into both. With the limit rule's release (a far-pulling limit row let go to its servo) the
    joint could then be driven past its limit and the chain blew up: the first three (an
    extreme table, a constant limit pose, and a constant curl that ``bench/adversary.py --harm
    overlap --scene tunnel`` found in its first generation) reached 2.4e5-5.1e5 J. A far-pulling
    limit row now holds its joint where it is; the fourth, evolved against that kernel, blew it
    up too (3.1e5 J) until the catch pushed spheres back out of the walls as well."""
    from snakewarp.controller import angle_table

    snake = SnakeConfig()
    tab = np.concatenate([
        _extreme_tables(snake, np.random.default_rng(0), 256)[222:223],
        _constant_limit_poses(snake, np.random.default_rng(0), 200)[192:193],
        angle_table(["(+ (- 0.5) (sqrt 1.2)) ; (sin (sin 3.1416))", TUNNEL_ADVERSARY], snake),
    ])
    r = simulate(tab, snake, scene=Scene.tunnel(snake), audit=True)
    gained = r.energy_j.max(axis=1) - r.energy_j[:, 0]
    assert np.all(gained < EXTRA_ENERGY_J) and np.all(r.max_speed_m_s < MAX_SPEED_M_S), (
        gained, r.max_speed_m_s)
    assert np.all(r.max_penetration_m < PENETRATION_M), r.max_penetration_m


def test_joints_pressed_against_the_tunnel_walls_keep_their_limits():
    """Blind extreme trials in the tunnel, before the joint stops (``joint_stops``), ended
    substeps up to 245 mrad past a joint limit, where the tolerance is 100: a joint solve that
    closed the gap of two held, sticking spheres (one pushed out of a wall) swung their joint
    0.4 rad in one substep, and the spin carried the next prediction 0.8 rad past the limit,
    more than one linearised limit row pulls back. These are the four of the 256 (seed 0) that
    broke the tolerance; the stops cut the approach speed at the limits."""
    snake = SnakeConfig()
    tab = _extreme_tables(snake, np.random.default_rng(0), 256)[[61, 85, 191, 255]]
    r = simulate(tab, snake, scene=Scene.tunnel(snake), audit=True)
    assert r.max_joint_excess_rad.max() < JOINT_EXCESS_RAD, r.max_joint_excess_rad


#: evolved by ``bench/adversary.py --harm excess --scene tunnel --generations 20`` against
#: 5439e5d (run 0): 115 mrad past a limit at a substep's end, before the second Newton step
WEDGE_ADVERSARY = (
    "(/ (- (sin (- (- 1.4 1.5708) segment_id)) (cos (- (+ time segment_id)))) (nop (cos (* time "
    "segment_id)))) ; (* (- (nop (nop (sqr time)))) (+ (sqrt time) (+ (sqr time) (/ 0.7 0.0))))")


def _audited_in_the_tunnel(phenotype: str, steps: int | None = None):
    """One genotype's audited trial (its first ``steps`` control steps) in the tunnel."""
    from snakewarp.controller import angle_table

    snake = SnakeConfig()
    tab = angle_table([phenotype], snake)[:, :steps]
    return simulate(tab, snake, scene=Scene.tunnel(snake), audit=True)


def test_a_tail_wedged_across_the_tunnel_keeps_its_joint_limits():
    """The tunnel is 1.2 diameters wide, so two touching spheres jam it once their link turns
    11.5 degrees from its axis. This gait bends the tail's last joint to its horizontal limit
    with spheres 13 and 14 held and sticking against opposite walls: the solve's attachment
    impulses are ~100x the usual, and its one linearised step, which holds the joint at the
    limit to first order, left it 115 mrad past (a printing build: step 2, substep 12). A second
    Newton step of the hard rows where the first leaves a joint past ``RESOLVE_EXCESS`` brought
    it to 33 mrad (40 substeps: 3.1), and 6.4 since that step moves the bodies' previous
    positions too (its correction leaves no spin to carry the joint on); 16.5 since it lets the
    held contacts slide (sixteenth session), under the 20 mrad that calls it."""
    r = _audited_in_the_tunnel(WEDGE_ADVERSARY)
    assert r.max_joint_excess_rad[0] < JOINT_EXCESS_RAD, r.max_joint_excess_rad


COIL_ADVERSARY = (
    "(+ (/ (sin (/ segment_id 1.0)) (nop (* 1.5708 1.5708))) (- (sqr (sqrt segment_id)))) ; "
    "(* (* (nop 3.1416) (/ 1.5708 segment_id)) (sin (sqrt 0.5)))")


def test_a_coil_the_tunnel_walls_press_keeps_its_segments_apart():
    """The overlap adversary in the tunnel (fourteenth session) found a constant curl whose coil
    rises against a wall's top edge: the catch pushed sphere 11 out of the wall and back into
    sphere 4, 8.95 mm deep at a substep's end (step 16). The self contacts are now pushed
    apart again after the catch, which then runs once more (``CATCH_ROUNDS``): 3.15 mm."""
    r = _audited_in_the_tunnel(COIL_ADVERSARY, steps=17)
    assert r.max_penetration_m[0] < PENETRATION_M, r.max_penetration_m


FLING_ADVERSARY = (
    "(nop (sqr (* 1.5708 time))) ; (/ (- (- (+ 0.9 1.5708) (/ segment_id time))) (/ (* (/ 1.5708 "
    "1.6) (sqrt segment_id)) (cos (nop time))))")


def test_the_second_newton_step_corrects_positions_without_flinging_the_chain():
    """The energy adversary in the tunnel (fourteenth session) found a gait whose spheres 4 and 5
    jam against opposite walls: at step 93 the second Newton step (a joint left past its limit)
    moved the head-side spheres up to 19 mm in one substep, and as velocity that flung the chain
    into the air with 33 J more (9.7 m/s, 22.8 J; 2.7 m/s and 11.7 J at 40 and 80 substeps).
    The second step corrects the first's linearisation, so it now moves the bodies' previous
    positions with them: a correction of positions, not motion (11.7 J, 3.4 m/s)."""
    r = _audited_in_the_tunnel(FLING_ADVERSARY, steps=96)
    assert r.max_speed_m_s[0] < 5.0, r.max_speed_m_s
    assert r.energy_j.max() < 15.0, r.energy_j.max()


#: evolved by ``bench/adversary.py --harm energy --scene tunnel --generations 20`` against
#: 4587693 (run 1): 23.5 J and 7.98 m/s in its first 40 steps, where 40 and 80 substeps give
#: 16.5 / 15.4 J and 4.6 / 3.6 m/s (within the bounds; physics README, "Not done")
JAM_ADVERSARY = (
    "(cos (sqr (+ (cos 1.5708) (* 1.5708 time)))) ; (/ (- (/ (* segment_id segment_id) 0.5)) "
    "(/ (* (/ 1.5708 1.6) (sqrt segment_id)) (cos (sqr (+ (cos 1.5708) (* 1.5708 time))))))")


def test_a_coil_jammed_between_the_walls_gains_no_more_than_finer_substeps_give():
    """The jam's first 40 steps reached 23.5 J on 4587693 and 25.4 J on 2d07975, where 40 and
    80 substeps give 16.5 and 15.4 J: the first Newton step closed the jammed links by rolling
    spheres along the walls. Since a step is cut back where it would turn a sphere more than
    ``STEP_TURN_MAX``: 15.6 J, 5.7 m/s."""
    r = _audited_in_the_tunnel(JAM_ADVERSARY, steps=40)
    assert r.energy_j.max() < 18.0, r.energy_j.max()
    assert r.max_speed_m_s[0] < 7.0, r.max_speed_m_s


#: evolved by ``bench/adversary.py --harm excess --scene tunnel --generations 20`` against
#: a0b124e (run 0), a kernel not kept: a vertical ramp into the limits under a constant
#: horizontal bend
RAMP_ADVERSARY = "(sqr (nop (* time 1.6))) ; (nop (- (* 3.1416 time) (- 3.1416 0.6)))"


def test_a_ramp_into_the_limits_in_the_tunnel_keeps_its_joint_limits():
    """a0b124e let the catch call the second Newton step (for a jammed coil's energy, which it
    fixed); this ramp then ended a substep 109.7 mrad past a limit in the tunnel, where this
    kernel keeps it within 16.4 mrad (1.1 at 40 substeps). Physics README, "Model and
    formulation" (the catch between the Newton steps, tried and taken back)."""
    r = _audited_in_the_tunnel(RAMP_ADVERSARY)
    assert r.max_joint_excess_rad[0] < JOINT_EXCESS_RAD, r.max_joint_excess_rad


#: the energy adversary's worst genotype in ``Scene.clutter`` of seed 0 (sixteenth session,
#: ``bench/adversary.py --harm energy --scene clutter``, run 2)
EDGE_ADVERSARY = (
    "(sin (- (sin 1.3) (- (+ time time) (sin (- (sin (sin 3.1416)) (- (+ time time) "
    "(cos segment_id))))))) ; (+ (* (cos (+ time segment_id)) (+ (* 1.5708 0.8) (+ 3.1416 "
    "1.5708))) (* (* (nop 3.1416) time) (sin (- (sin 1.3) (- (+ time time) (cos segment_id))))))"
)


def test_a_chain_held_over_a_box_edge_keeps_its_limits_and_its_speed():
    """Segment 9 resting on a box, segment 10 against its side, both sticking: the second
    Newton step could not bring joint 10 back within its limit (44, 92, 121 mrad past at every
    other substep, pulled back between), and the swing flung the tail up at 13.2 m/s. The
    second step now lets the held contacts slide (physics README, "Evidence", clutter)."""
    from snakewarp.controller import angle_table

    snake = SnakeConfig()
    r = simulate(angle_table([EDGE_ADVERSARY], snake), snake, scene=Scene.clutter(snake, 0),
                 audit=True)
    assert r.max_joint_excess_rad[0] < 0.05, r.max_joint_excess_rad
    assert r.max_speed_m_s[0] < 5.0, r.max_speed_m_s


def test_a_link_jammed_across_the_tunnel_does_not_whip_its_tail():
    """Table 409 of seed 17's blind extreme tables in the tunnel (``bench/robustness.py --scene
    tunnel``): at step 10, substep 10, the last link swings into both walls at once, spheres 13
    and 14 are pushed out of opposite walls and held sticking, and the joint solve could close
    the link only by rolling both along the walls: its one linearised step turned them 0.5 rad
    and whipped sphere 13 to 10.1 m/s (bound 10; 2.0 at 40 substeps over these 11 steps). A
    Newton step that would turn a sphere more than ``STEP_TURN_MAX`` is now cut back to it, and
    the second step completes the hard rows as a correction: 4.3 m/s."""
    snake = SnakeConfig(n_steps=11)
    tab = _extreme_tables(SnakeConfig(n_steps=30), np.random.default_rng(17), 1024)[409:410, :12]
    r = simulate(tab, snake, scene=Scene.tunnel(snake), audit=True)
    assert r.max_speed_m_s[0] < 5.0, r.max_speed_m_s
    assert r.max_joint_excess_rad[0] < 0.05, r.max_joint_excess_rad


def test_rolling_resistance_brings_the_rolling_arc_to_rest():
    """Constant limit poses with every vertical axis at -limit stand as an upright arc. With
    freely rolling spheres a few of them roll on like a wheel over the flat floor; which ones
    depends on the last bits of the arithmetic and on self contacts (seed 25, table 21 since
    they are held, ``self_static_friction``; seed 9, table 39 since the joint stops; seed 24,
    table 141 before them; seed 23, table 121 and seed 6, table 13 with earlier solvers). With a
    rolling resistance of 0.1 mm this one stops, as it does in MuJoCo, gaining no more
    energy than the servos' own work. (Of the 22 arcs of seeds 6-25 that roll faster than
    5 cm/s, 3 stop so, as 3 of 14, of 8 and of 9 did before; with held self contacts 7 of 25
    stop below 5 mm/s; the others keep moving with the servos' work, physics README, "Rolling
    resistance". This arc also stops at 10 or 40 substeps: most such arcs are the default
    step's; MuJoCo stops it with contacts of every stiffness from 0.2 to 2 ms, same section.)"""
    tab = _constant_limit_poses(SnakeConfig(), np.random.default_rng(25), 200)[21:22]
    free, resisted = SnakeConfig(), SnakeConfig(rolling_resistance_m=1e-4)
    r_free, r_res = simulate(tab, free), simulate(tab, resisted)
    assert _last_second_speed(r_free, free)[0] > 0.05
    assert _last_second_speed(r_res, resisted)[0] < 0.005
    k = round(1.0 / free.dt_control_s)
    assert r_res.energy_j[0, -1] <= r_res.energy_j[0, -1 - k] + 1e-3
    assert r_res.energy_j.max() < r_res.energy_j[0, 0] + EXTRA_ENERGY_J


#: a GP gait (the resampled-ensemble trial's best of run, README "Chaotic gaits"): every vertical
#: axis at its limit, a horizontal step travelling along the body; it stands up as an arc whose
#: head leans on segment 7
UPRIGHT_ARC = "(- segment_id time) ; 3.1416"


def test_self_friction_acts_between_segments_only():
    """``self_friction`` changes trials with self contacts and nothing else: no reference gait
    touches itself, so all nine run bit for bit the same with frictionless self contacts."""
    from snakewarp.controller import joint_angles

    snake, free = SnakeConfig(), SnakeConfig(self_friction=0.0)
    tabs = np.stack([g(snake) for g in gaits.REFERENCE_GAITS.values()])
    assert np.array_equal(simulate(tabs, snake).com, simulate(tabs, free).com)
    arc = joint_angles(UPRIGHT_ARC, snake)[None]
    assert not np.array_equal(simulate(arc, snake).com, simulate(arc, free).com)


def test_self_contact_friction_holds_the_upright_arc_once_the_step_resolves_it():
    """Without the position-level hold (``self_static_friction=False``, the default until the
    twentieth session): at 320 substeps (0.16 ms) friction between the segments holds the
    upright arc, as in MuJoCo (0.014 m/s at 0.1 ms): 0.043 m/s, against 0.130 with frictionless
    self contacts. At 20 substeps it does not (0.138 and 0.137 m/s): the joint solve, which does not
    see self contacts, slides the head along segment 7 by about tau h^2 / I each substep, and the
    velocity pass stops the sliding speed but not that slip (physics README, "Self-contact
    friction creeps at the default step")."""
    from snakewarp.controller import joint_angles

    speeds = []
    for mu in (None, 0.0):
        snake = SnakeConfig(substeps=320, self_friction=mu, self_static_friction=False)
        r = simulate(joint_angles(UPRIGHT_ARC, snake)[None], snake)
        speeds.append(np.linalg.norm(r.com[0, -1, :2] - r.com[0, 0, :2]) / snake.trial_s)
    held, free = speeds
    assert held < 0.5 * free and free > 0.1, speeds


def test_self_static_friction_holds_the_upright_arc_at_the_default_step():
    """With ``self_static_friction`` (the default) the upright arc's sticking self contact mostly
    holds at the default 20 substeps (0.049 m/s; MuJoCo 0.014, 0.138 without it; the guard that
    keeps its joints within HOLD_EXCESS of their limits lets the rest creep); frictionless self
    contacts have no static cone, so the option leaves them bit for bit as they were."""
    from snakewarp.controller import joint_angles

    def run(**kw) -> tuple[np.ndarray, float]:
        snake = SnakeConfig(**kw)
        com = simulate(joint_angles(UPRIGHT_ARC, snake)[None], snake).com
        return com, np.linalg.norm(com[0, -1, :2] - com[0, 0, :2]) / snake.trial_s

    (_, creep), (_, held) = run(self_static_friction=False), run()
    assert held < 0.07 and creep > 0.1, (held, creep)
    slid, slid_held = run(self_friction=0.0, self_static_friction=False), run(self_friction=0.0)
    assert np.array_equal(slid[0], slid_held[0])


def test_self_static_friction_keeps_extreme_tables_within_the_bounds():
    """Holding self contacts turns spheres against their joints' limits; the guard keeps it
    within HOLD_EXCESS (seed 14's blind extreme tables, bench/robustness.py's second set: 19.6
    mrad past a limit at a substep's end, 13.7 without; unguarded 66)."""
    snake = SnakeConfig(n_steps=30)
    r = simulate(_extreme_tables(snake, np.random.default_rng(14), 1024), snake, audit=True)
    assert np.isfinite(r.com).all()
    assert r.max_joint_excess_rad.max() < 0.025 and r.max_speed_m_s.max() < 10.0
    assert r.max_penetration_m.max() < 0.005


def _rubble(rng: np.random.Generator) -> Scene:
    """Low boxes (1-4 cm) scattered under and around the initial pose."""
    lo = np.column_stack([rng.uniform(-1.0, 1.0, (40, 2)), np.zeros(40)])
    size = np.column_stack([rng.uniform(0.03, 0.12, (40, 2)), rng.uniform(0.01, 0.04, 40)])
    return Scene("rubble", np.stack([lo, lo + size], axis=1))


@pytest.mark.parametrize("scene_name", ["flat", "challenging", "rubble"])
def test_constant_poses_at_the_limits_come_to_rest(scene_name):
    """A constant desired pose, however infeasible (curled into the ground or into itself), must
    settle: no energy gained beyond the servos' own work, no travel, and by the end at rest,
    but for rare slow movers. With the settled joint solve (12 sweeps) two of the 260 poses
    (every vertical axis at -limit) keep moving in the last second: on the flat floor an upright
    arc rolls on like a wheel at 0.07 m/s with constant energy (rigid contacts have no rolling
    resistance; MuJoCo brings the same table to rest), on rubble a coil shifts at 0.12 m/s
    with servo work (+0.65 J in that second). With 6 sweeps the unsettled solve damped both."""
    snake = SnakeConfig()
    rng = np.random.default_rng(6)
    n = 200 if scene_name == "flat" else 60
    tab = _constant_limit_poses(snake, rng, n)
    if scene_name == "rubble":
        r = simulate(tab, snake, scene=_rubble(rng), drop_height_m=0.05)
    else:
        r = simulate(tab, snake, scene=Scene.by_name(scene_name, snake, seed=0))
    assert np.all(r.energy_j.max(axis=1) < r.energy_j[:, 0] + EXTRA_ENERGY_J), r.energy_j.max()
    assert _fitness(r, snake).max() < EXPLOIT_FITNESS
    speed = _last_second_speed(r, snake)
    assert np.mean(speed >= REST_M_S) <= 0.02 and speed.max() < 3 * REST_M_S, speed.max()
    assert r.max_penetration_m.max() < PENETRATION_M


def test_population_too_large_for_memory_is_refused_with_the_largest_that_fits():
    snake = SnakeConfig(n_steps=1)
    huge = np.broadcast_to(np.zeros((1, 1, snake.n_joints, 2), np.float32),
                           (10**10, 1, snake.n_joints, 2))
    with pytest.raises(MemoryError, match=r"snakes need .* GiB on cpu .* at most about \d+"):
        simulate(huge, snake)


def test_memory_check_counts_what_the_cuda_pool_holds_as_free(monkeypatch):
    """On CUDA the arrays of earlier launches stay reserved by Warp's memory pool after they are
    freed; the check hands them back to the driver before it refuses (the GPU machine's search
    refused 4,194,304 snakes with 44 of 80 GiB 'free' after a launch of 2,097,152)."""
    import warp as wp

    from snakewarp.physics import _simulate

    class PooledGpu:
        is_cpu = False
        free_memory = 10 * 2**30  # the pool still reserves 30 GiB of freed arrays
        threshold = 2**62

    gpu = PooledGpu()

    def synchronize(dev):
        if dev.threshold == 0:  # the pool releases what it reserves beyond the threshold
            dev.free_memory = 40 * 2**30

    monkeypatch.setattr(wp, "get_device", lambda d: gpu)
    monkeypatch.setattr(wp, "is_mempool_enabled", lambda d: True)
    monkeypatch.setattr(wp, "get_mempool_release_threshold", lambda d: d.threshold)
    monkeypatch.setattr(wp, "set_mempool_release_threshold",
                        lambda d, t: setattr(d, "threshold", t))
    monkeypatch.setattr(wp, "synchronize_device", synchronize)
    _simulate._check_fits(1000, 20 * 2**20, "cuda:0")  # 19.5 GiB: fits once the pool let go
    assert gpu.threshold == 2**62  # the pool's own setting is restored
    with pytest.raises(MemoryError, match=r"40.0 GiB are free"):
        _simulate._check_fits(2000, 20 * 2**20, "cuda:0")  # 39 GiB > 90 % of 40


def test_profiled_kernel_gives_the_same_results_and_counts_every_phase():
    """bench/phases.py's variant reads the clock between phases and changes nothing else."""
    from snakewarp.physics._kernels import PHASES

    snake = SnakeConfig(n_steps=5)
    tab = np.stack([_sidewinding(snake, 1.0, steps=5)] * 2)
    plain = simulate(tab, snake, scene=Scene.challenging(snake, seed=2))
    prof = simulate(tab, snake, scene=Scene.challenging(snake, seed=2), profile=True)
    assert np.array_equal(plain.com, prof.com) and plain.phase_cycles is None
    assert prof.phase_cycles.shape == (2, len(PHASES))
    assert (prof.phase_cycles > 0).all()
    sweeps, rows = prof.solver_sweeps.T  # at least one sweep a substep, at most 14 rows each
    assert (sweeps >= 5 * snake.substeps).all() and (sweeps <= rows).all()
    assert (rows <= snake.n_joints * sweeps).all()
    per = prof.substep_sweeps  # each substep's sweeps: at least one, at most the cap
    assert per.shape == (2, 5 * snake.substeps) and np.array_equal(per.sum(axis=1), sweeps)
    assert per.min() >= 1 and per.max() <= snake.solver_sweeps


def test_the_joint_solve_settles_in_few_sweeps():
    """The first check of a substep lets sliding contacts go before it saturates any servo, and
    a check clamps only the servos at least halfway from their limit to the worst excess.
    Checking the servos from the first solve (every contact held as sticking) and clamping every
    one over its limit at once overshot: the reference gaits took 5.7 sweeps a substep (4.1-7.3
    a gait), 3.6 (3.0-5.0) with the contacts first alone, and take 3.4 (2.9-4.5) now. Counted by
    the profiled kernel."""
    snake = SnakeConfig(n_steps=40)
    ref = np.stack([g(snake)[:40] for g in gaits.REFERENCE_GAITS.values()])
    sweeps = simulate(ref, snake, profile=True).solver_sweeps[:, 0]
    per_substep = sweeps / (snake.n_steps * snake.substeps)
    assert per_substep.mean() < 3.5 and per_substep.max() < 4.8, per_substep
