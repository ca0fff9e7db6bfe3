"""Winch: cable length <-> servo steps."""

import numpy as np
import pytest

import cdpr


def test_length_per_step_is_the_helix_over_4096_steps(robot):
    # Seed winch: 32 mm drum, 0.5 mm cable, 1 mm pitch: r = 16.25 mm.
    r, lead = 0.01625, 0.001 / (2 * np.pi)
    expect = 2 * np.pi * np.hypot(r, lead) / 4096
    assert np.allclose(robot.length_per_step, expect, rtol=1e-15)
    assert robot.winches[0]["steps_per_rev"] == 4096 and robot.winches[0]["reference_length"] == 1.05


def test_steps_round_trip_within_half_a_step(robot, circle):
    lengths = robot.inverse_kinematics(circle)
    steps = robot.length_to_steps(lengths)
    assert steps.dtype == np.int32 and steps.shape == (5, 4)
    back = robot.steps_to_length(steps)
    assert (np.abs(back - lengths) <= robot.length_per_step / 2 + 1e-15).all()
    exact = robot.length_to_steps(lengths, exact=True)
    assert exact.dtype == np.float64 and np.array_equal(np.round(exact).astype(np.int32), steps)
    assert np.allclose(robot.steps_to_length(exact), lengths, rtol=0, atol=1e-12)
    # The reference length sits at the zero offset.
    assert (robot.length_to_steps([1.05] * 4) == 0).all()


def test_lengths_beyond_the_multi_turn_range_are_input_errors(robot):
    with pytest.raises(cdpr.InputError, match=r"^lengths\[1\]: cable 3: .* steps is outside the servo's multi-turn range$"):
        robot.length_to_steps([[1.0] * 4, [1.0, 1.0, 3.0, 1.0]])
    with pytest.raises(cdpr.InputError, match="steps contains NaN"):
        robot.steps_to_length([np.nan, 0, 0, 0])
