"""Reference gait tables: shapes, limits, phase relations, mirror images."""

from __future__ import annotations

import math

import numpy as np
import pytest

from snakewarp.gaits import (
    REFERENCE_GAITS,
    lateral_undulation,
    mirror,
    perturbed_copies,
    rectilinear,
    rolling,
    serpenoid,
    sidewinding,
    zero,
)
from snakewarp.snake import SnakeConfig

SNAKE = SnakeConfig()


@pytest.mark.parametrize("name", sorted(REFERENCE_GAITS))
def test_reference_gait_shape_dtype_limits(name: str) -> None:
    table = REFERENCE_GAITS[name](SNAKE)
    assert table.shape == (SNAKE.n_steps, SNAKE.n_joints, 2)
    assert table.dtype == np.float32
    assert np.all(np.isfinite(table))
    assert np.abs(table).max() <= SNAKE.joint_limit_rad + 1e-7


def test_reference_gaits_include_several_sidewinding_wave_numbers() -> None:
    assert sum(name.startswith("sidewinding") for name in REFERENCE_GAITS) >= 3
    for name in ("zero", "lateral_undulation", "rolling", "rectilinear"):
        assert name in REFERENCE_GAITS


def test_other_snake_sizes_and_steps() -> None:
    snake = SnakeConfig(n_segments=7, n_steps=11)
    assert sidewinding(snake).shape == (11, 6, 2)
    assert zero(snake, steps=3).shape == (3, 6, 2)


def test_clamped_to_joint_limit() -> None:
    table = sidewinding(SNAKE, amp_h=3.0, amp_v=3.0)
    lim = np.float32(SNAKE.joint_limit_rad)
    assert table.max() == lim and table.min() == -lim


def test_sidewinding_formula_and_quarter_period() -> None:
    period_s, waves = 1.0, 1.5
    table = sidewinding(SNAKE, waves=waves, period_s=period_s, amp_h=0.5, amp_v=0.25)
    t = np.arange(SNAKE.n_steps)[:, None] * SNAKE.dt_control_s
    j = np.arange(SNAKE.n_joints)[None, :]
    phase = 2 * np.pi * t / period_s - 2 * np.pi * waves * j / SNAKE.n_joints
    np.testing.assert_allclose(table[..., 0], 0.5 * np.sin(phase), atol=1e-6)
    # The vertical wave is the horizontal one delayed by a quarter period.
    quarter = round(0.25 * period_s / SNAKE.dt_control_s)
    np.testing.assert_allclose(
        table[quarter:, :, 1] / 0.25, table[:-quarter, :, 0] / 0.5, atol=1e-5
    )
    # Vertical extremes where the horizontal angle crosses zero.
    at_zero_h = np.abs(table[..., 0]) < 1e-3
    assert at_zero_h.any()
    np.testing.assert_allclose(np.abs(table[..., 1][at_zero_h]), 0.25, atol=1e-3)


def test_travelling_wave_runs_head_to_tail() -> None:
    # One wave whose period spans n_joints control steps: the wave moves one joint per step.
    period_s = SNAKE.n_joints * SNAKE.dt_control_s
    table = lateral_undulation(SNAKE, waves=1.0, period_s=period_s)
    np.testing.assert_allclose(table[1:, 1:, 0], table[:-1, :-1, 0], atol=1e-6)
    assert not np.allclose(table[1:, :-1, 0], table[:-1, 1:, 0], atol=1e-3)
    assert np.all(table[..., 1] == 0)


def test_rolling_is_in_phase_along_body() -> None:
    table = rolling(SNAKE)
    np.testing.assert_array_equal(table, np.repeat(table[:, :1], SNAKE.n_joints, axis=1))
    # Horizontal and vertical in quadrature: (h, v) on a circle of radius amp.
    np.testing.assert_allclose(np.hypot(table[..., 0], table[..., 1]), 0.3, atol=1e-6)


def test_rectilinear_is_vertical_only_and_runs_tail_to_head() -> None:
    table = rectilinear(SNAKE)
    assert np.all(table[..., 0] == 0)
    assert np.abs(table[..., 1]).max() > 0.3
    period_s = SNAKE.n_joints * SNAKE.dt_control_s
    table = rectilinear(SNAKE, waves=1.0, period_s=period_s)
    np.testing.assert_allclose(table[1:, :-1, 1], table[:-1, 1:, 1], atol=1e-6)


def test_zero_is_zero() -> None:
    assert not zero(SNAKE).any()


def test_mirror_negates_horizontal_only_and_is_an_involution() -> None:
    table = sidewinding(SNAKE, amp_h=0.5, amp_v=0.25)
    m = mirror(table)
    np.testing.assert_array_equal(m[..., 0], -table[..., 0])
    np.testing.assert_array_equal(m[..., 1], table[..., 1])
    np.testing.assert_array_equal(mirror(m), table)
    # Mirroring a sine gait is the same as shifting its horizontal wave by half a period.
    shifted = serpenoid(
        SNAKE,
        amp_h=-0.5,
        amp_v=0.25,
        waves_h=1.0,
        waves_v=1.0,
        period_s=1.0,
        phase_v=-0.5 * math.pi,
    )
    np.testing.assert_allclose(m, shifted, atol=1e-6)
    assert mirror(np.stack([table, table])).shape == (2, *table.shape)


def test_bad_arguments_raise() -> None:
    with pytest.raises(ValueError, match="period_s"):
        sidewinding(SNAKE, period_s=0.0)
    with pytest.raises(ValueError, match="steps"):
        zero(SNAKE, steps=0)


def test_perturbed_copies_keep_copy_zero_exact_and_are_seeded() -> None:
    tables = np.stack([sidewinding(SNAKE), rolling(SNAKE)])
    ens = perturbed_copies(tables, 4)
    assert ens.shape == (8, *tables.shape[1:]) and ens.dtype == np.float32
    np.testing.assert_array_equal(ens[0], tables[0])
    np.testing.assert_array_equal(ens[4], tables[1])
    noise = ens.reshape(2, 4, *tables.shape[1:]) - tables[:, None]
    assert 0.9e-3 < noise[:, 1:].std() < 1.1e-3  # 1 mrad
    assert not np.array_equal(ens[1], ens[2])
    np.testing.assert_array_equal(ens, perturbed_copies(tables, 4))
    assert not np.array_equal(ens, perturbed_copies(tables, 4, seed=1))
    np.testing.assert_array_equal(perturbed_copies(tables, 1), tables)
    with pytest.raises(ValueError, match="copies"):
        perturbed_copies(tables, 0)
