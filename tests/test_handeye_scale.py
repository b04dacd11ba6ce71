"""Issue 28 item 6: hand-eye time and memory linear in the number of poses (the closed form, the motion hint)."""

from __future__ import annotations

import numpy as np
import pytest

from camtip import se3
from camtip.estimation.handeye import MAX_ALL_PAIRS_POSES, PAIR_STRIDES, _pairs, closed_form, motion_axes
from camtip.simulate import simulate_hand_eye

pytestmark = pytest.mark.unit


def test_every_pair_up_to_the_suites_sizes():
    """Up to MAX_ALL_PAIRS_POSES the pairs (hence the closed form) are what they were: every i < j."""
    for count in (3, 12, MAX_ALL_PAIRS_POSES):
        i, j = _pairs(count)
        assert len(i) == count * (count - 1) // 2 and np.all(i < j)


@pytest.mark.parametrize("count", [MAX_ALL_PAIRS_POSES + 1, 400, 2000])
def test_beyond_a_linear_number_of_pairs_touching_every_pose(count):
    i, j = _pairs(count)
    assert len(i) <= PAIR_STRIDES * count
    assert np.all(i != j) and np.all((0 <= j) & (j < count))
    uses = np.bincount(np.concatenate([i, j]), minlength=count)
    assert uses.min() == uses.max() >= 2 * 15  # every pose in as many pairs, at least 15 strides (rounding merges some)
    assert np.abs(j - i).max() >= count // 3  # far poses too, not only neighbours


def test_the_closed_form_of_400_exact_poses_is_exact():
    """400 poses was a MemoryError (43.7 GiB) in motion_axes; the closed form stays exact on exact data."""
    simulation = simulate_hand_eye(400, np.random.default_rng(1))
    cMo = se3.inverse(simulation.bMe @ simulation.eMc_true) @ simulation.bMo_true
    eMc = closed_form(simulation.bMe, cMo)
    assert np.abs(eMc - simulation.eMc_true).max() < 1e-9
    count, axis = motion_axes(simulation.bMe)
    assert count == 2 and np.isclose(np.linalg.norm(axis), 1.0)


def test_the_motion_axis_has_a_fixed_sign():
    """Rotations about one axis: the axis comes out with its largest component positive, whatever the solver's sign."""
    rng = np.random.default_rng(2)
    axis = np.array([0.2, -0.9, 0.3]) / np.linalg.norm([0.2, -0.9, 0.3])
    for poses in (8, 300):
        bMe = np.array([se3.make_pose(se3.exp_so3(axis * a), rng.normal(size=3)) for a in rng.uniform(-1, 1, poses)])
        for flipped in (bMe, bMe[::-1]):
            count, found = motion_axes(flipped)
            assert count == 1 and np.allclose(found, -axis, atol=1e-9)
