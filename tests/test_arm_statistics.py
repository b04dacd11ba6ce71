"""Seeded statistics of camtip.arm: the kinematic-error draw and the pose errors it makes."""

from __future__ import annotations

import numpy as np
import pytest

from camtip import arm, se3
from camtip.estimation.stats import chi2_quantile

pytestmark = pytest.mark.statistical

FALSE_ALARM = 1e-4
"""Two-sided probability of each seeded check below failing on a correct draw."""


def _chi2_bounds(dof: int) -> tuple[float, float]:
    return chi2_quantile(0.5 * FALSE_ALARM, dof), chi2_quantile(1.0 - 0.5 * FALSE_ALARM, dof)


def test_the_draw_has_the_sizes_asked_for():
    sizes = dict(translation_m=0.0004, rotation_rad=0.003, zero_offset_rad=0.001)
    errors = arm.draw_kinematic_errors(2000, np.random.default_rng(21), **sizes)
    sigma = np.array([sizes["translation_m"]] * 3 + [sizes["rotation_rad"]] * 3)
    low, high = _chi2_bounds(2000)
    for column in range(6):  # each of the 6 placement axes: sum of (x/sigma)^2 ~ chi2(2000)
        statistic = float(np.sum((errors.placement_twists[:, column] / sigma[column]) ** 2))
        assert low < statistic < high, (column, statistic)
    statistic = float(np.sum((errors.zero_offsets / sizes["zero_offset_rad"]) ** 2))
    assert low < statistic < high
    # zero means: |mean| / (sigma / sqrt(n)) is standard normal; 4 is a 6e-5 two-sided tail
    assert np.all(np.abs(errors.placement_twists.mean(axis=0)) < 4 * sigma / np.sqrt(2000))
    assert abs(errors.zero_offsets.mean()) < 4 * sizes["zero_offset_rad"] / np.sqrt(2000)


def test_the_draw_is_seeded_and_the_defaults_are_issue_30s():
    a = arm.draw_kinematic_errors(6, np.random.default_rng(3))
    b = arm.draw_kinematic_errors(6, np.random.default_rng(3))
    assert np.array_equal(a.placement_twists, b.placement_twists) and np.array_equal(a.zero_offsets, b.zero_offsets)
    assert (arm.DEFAULT_PLACEMENT_TRANSLATION_M, arm.DEFAULT_PLACEMENT_ROTATION_RAD) == (0.0005, 0.002)


def test_recorded_and_true_poses_differ_by_the_predicted_millimetres():
    """Over seeded arms, the squared end-effector error sum has the mean and spread of its quadratic form.

    Per arm, ``S = sum_i |d_i|^2`` (translation, or rotation, of ``log(inverse(bMe_recorded) @
    bMe_true)`` over its views) is to first order ``x^T A x`` with ``x`` the drawn errors
    (``x ~ N(0, D)``) and ``A = sum_i J_i^T J_i``: mean ``tr(M)``, variance ``2 tr(M^2)``
    with ``M = D^1/2 A D^1/2``. Summed over independent arms the total is near-normal; it must
    lie within 4 standard deviations of its mean (a 6e-5 two-sided tail), the first-order model's
    bias (relative ~ error/lever arm, 1e-2) being well inside that.
    """
    per_joint = np.array([arm.DEFAULT_ZERO_OFFSET_RAD**2 + arm.DEFAULT_PLACEMENT_ROTATION_RAD**2]
                         + [arm.DEFAULT_PLACEMENT_TRANSLATION_M**2] * 3 + [arm.DEFAULT_PLACEMENT_ROTATION_RAD**2] * 2)
    root = np.sqrt(np.tile(per_joint, 6))
    totals = {"translation": [0.0, 0.0, 0.0], "rotation": [0.0, 0.0, 0.0]}  # observed, mean, variance
    rms = {"translation": [], "rotation": []}
    for seed in range(24):
        views = arm.simulate_arm_views(6, np.random.default_rng(100 + seed))
        errors = se3.log_se3(se3.inverse(views.bMe_recorded) @ views.bMe_true)
        jacobian = arm.correction_jacobian(views.nominal, np.zeros(36), views.configurations)
        for name, rows in (("translation", slice(0, 3)), ("rotation", slice(3, 6))):
            block = jacobian[:, rows] * root
            m = np.einsum("nri,nrj->ij", block, block)
            totals[name][0] += float(np.sum(errors[:, rows] ** 2))
            totals[name][1] += float(np.trace(m))
            totals[name][2] += 2.0 * float(np.trace(m @ m))
            rms[name].append(np.sqrt(np.mean(np.sum(errors[:, rows] ** 2, axis=1))))
    for name, (observed, mean, variance) in totals.items():
        assert abs(observed - mean) < 4.0 * np.sqrt(variance), (name, observed, mean, np.sqrt(variance))
    # the generator's scale (issue 27: millimetres): RMS over views and arms of 2-10 mm and 5-15 mrad
    assert 0.002 < np.mean(rms["translation"]) < 0.010
    assert 0.005 < np.mean(rms["rotation"]) < 0.015


def test_pose_error_covariance_is_the_jacobians_quadratic_form():
    views = arm.simulate_arm_views(3, np.random.default_rng(5))
    covariance = arm.pose_error_covariance(views.nominal, views.configurations, translation_m=0.001,
                                           rotation_rad=0.0, zero_offset_rad=0.0)
    jacobian = arm.correction_jacobian(views.nominal, np.zeros(36), views.configurations)
    translations = np.concatenate([np.arange(k * 6 + 1, k * 6 + 4) for k in range(6)])
    expected = 1e-6 * jacobian[:, :, translations] @ np.swapaxes(jacobian[:, :, translations], 1, 2)
    assert np.allclose(covariance, expected, rtol=1e-12, atol=1e-20)
