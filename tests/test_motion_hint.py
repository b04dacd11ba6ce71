"""The operator's hint on undetermined hand-eye directions describes the robot poses given, not the
ones the gating kept (docs/how-it-works.md, hand-eye step 3: "Undetermined motion ... is described on
the robot poses given, never on the ones the gating kept")."""

from __future__ import annotations

import numpy as np
import pytest

from camtip import calibrate, se3
from camtip.estimation.handeye import describe_motion
from camtip.model import Measurements
from camtip.simulate import simulate_hand_eye

pytestmark = pytest.mark.unit

GROSS = np.array([0.05, -0.03, 0.04, 0.1, 0.05, -0.08])
"""A misdetected board (5-6 cm, 8 deg): far beyond the 0.3 mm noise, the gating rejects it."""


def _one_axis_and_two_rejected_about_another(rng, count=10):
    """``count`` poses turned about one axis (0 to 1.2 rad) and two more turned about a second axis whose
    board poses are gross errors: the poses given rotate about two axes, the poses kept about one.

    Returns ``bMe`` (count + 2, 4, 4) and ``cMo`` (count + 2, 4, 4)."""
    sim = simulate_hand_eye(count, rng)
    axis = se3.exp_so3(rng.normal(size=3)) @ [0.0, 0.0, 1.0]
    other = np.cross(axis, rng.normal(size=3))
    other /= np.linalg.norm(other)
    turns = se3.make_pose(se3.exp_so3(np.outer(np.linspace(0.0, 1.2, count), axis)), np.zeros((count, 3)))
    extra = se3.make_pose(se3.exp_so3(np.outer([0.5, -0.5], other)), np.zeros((2, 3)))
    bMe = sim.bMe[0] @ np.concatenate([turns, extra])
    cMo = se3.inverse(bMe @ sim.eMc_true) @ sim.bMo_true
    cMo[:, :3, 3] += rng.normal(size=(len(bMe), 3)) * 3e-4
    cMo[count:] = cMo[count:] @ se3.exp_se3(GROSS)
    return bMe, cMo


def test_undetermined_directions_are_described_on_the_poses_given_not_the_kept():
    rng = np.random.default_rng(1)
    bMe, cMo = _one_axis_and_two_rejected_about_another(rng)
    given, kept = describe_motion(bMe), describe_motion(bMe[:-2])
    assert given != kept and "all rotations about one axis" in kept  # the case tells the two apart

    result = calibrate(Measurements(None, cMo, bMe=bMe, numbers=list(range(len(bMe)))), None)

    assert list(result.diagnostics.outliers) == [len(bMe) - 2, len(bMe) - 1]
    assert not result.determined
    descriptions = [d.description for d in result.diagnostics.unobservable]
    assert [d.kind for d in result.diagnostics.unobservable] == ["translation", "rotation"]
    assert all(given in text and kept not in text for text in descriptions), descriptions
