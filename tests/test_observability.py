"""What the data do not determine, and how it is said."""

import numpy as np

from camtip import calibrate, se3
from camtip.estimation.observability import information_ratios, unobservable_directions
from camtip.simulate import Scenario, simulate


def test_generalised_ratios_against_a_direct_check(rng):
    a = rng.normal(size=(6, 6))
    data, prior = a @ a.T, np.diag(rng.uniform(1, 100, 6))
    ratios, vectors = information_ratios(data, prior)
    for value, u in zip(ratios, vectors.T):
        np.testing.assert_allclose(data @ u, value * prior @ u, atol=1e-9)
        assert abs(u @ prior @ u - 1) < 1e-9


def test_offsets_on_a_line_leave_the_rotation_about_that_line(rng):
    sim = simulate(Scenario(6, 0.06, "line"), rng)
    result = calibrate(sim.measurements, sim.setup)
    rotations = [d for d in result.diagnostics.unobservable if d.kind == "rotation"]
    assert rotations, [d.description for d in result.diagnostics.unobservable]
    weakest = rotations[0]
    points = sim.setup.tooltip_nominal + sim.measurements.offsets
    line = np.linalg.svd(points - points.mean(axis=0))[2][0]
    assert abs(weakest.axis_direction_e @ line) > 0.99
    # the axis passes through the points (within a millimetre)
    offset = points.mean(axis=0) - weakest.axis_point_e
    assert np.linalg.norm(offset - (offset @ line) * line) < 1e-3
    assert "lie on a line" in weakest.description and "spread them in a plane" in weakest.description
    assert weakest.description in result.diagnostics.warnings


def test_equal_offsets_say_only_the_tooltip_is_calibrated(rng):
    sim = simulate(Scenario(4, 0.015, "same"), rng)
    result = calibrate(sim.measurements, sim.setup)
    assert len(result.diagnostics.unobservable) >= 3
    assert all("nearly equal" in d.description and "only the tooltip is calibrated" in d.description
               for d in result.diagnostics.unobservable)
    # the camera rotation stays near the robot model's value (the translation the data fix
    # tilts it by about |translation error| / 0.28 m, one prior sigma), not the 100 degrees
    # of a closed-form fit: within four prior sigmas
    angle = se3.rotation_angle(result.camera.aMb[:3, :3].T @ sim.setup.eMc_nominal[:3, :3])
    assert angle < 4 * sim.setup.prior_std_rotation_rad


def test_spread_offsets_determine_everything(rng):
    sim = simulate(Scenario(12, 0.06, "box"), rng)
    result = calibrate(sim.measurements, sim.setup)
    assert result.diagnostics.unobservable == []
    ratios, _ = information_ratios(result.diagnostics.data_information, result.diagnostics.prior_information)
    assert ratios.min() > 0.25
    assert unobservable_directions(result.diagnostics.data_information, result.diagnostics.prior_information, result.camera.aMb,
                                   sim.setup.tooltip_nominal + sim.measurements.offsets) == []


def test_a_translation_and_a_rotation_are_described_as_what_they_are():
    """Data with no information along one translation of xi (camera x), then along one
    rotation (about camera z): each is reported as that kind, with its direction in the
    end-effector frame, and described in those words."""
    eMc = se3.make_pose(se3.exp_so3(np.array([0.3, -1.0, 0.2])), np.array([0.01, 0.1, -0.02]))
    prior = np.diag([1e4] * 3 + [1e3] * 3)
    points = np.random.default_rng(3).uniform(-0.06, 0.06, size=(12, 3))
    for index, kind, words in ((0, "translation", "translation of the camera along"),
                               (5, "rotation", "rotation of the camera about the axis through")):
        data = 100.0 * prior
        data[index, :], data[:, index] = 0.0, 0.0
        (direction,) = unobservable_directions(data, prior, eMc, points)
        assert direction.kind == kind and direction.description.startswith(words), direction.description
        np.testing.assert_allclose(np.abs(direction.axis_direction_e), np.abs(eMc[:3, :3][:, index % 3]), atol=1e-12)
