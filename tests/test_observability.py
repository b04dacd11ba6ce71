"""What the data do not determine, and how it is said."""

import numpy as np
import pytest

from camtip import calibrate, se3
from camtip.estimation import observability
from camtip.estimation.observability import UNOBSERVABLE_RATIO, information_ratios, unobservable_directions
from camtip.simulate import Scenario, simulate

pytestmark = pytest.mark.unit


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


def _rotation_twist_c(eMc, point_e, axis_e):
    """The camera-frame right twist of a unit rotation about the end-effector-frame axis (point, direction)."""
    return se3.adjoint(se3.inverse(eMc)) @ np.concatenate([np.cross(point_e, axis_e), axis_e])


def _null_space(kind, eMc, rng):
    """Twists (6, k) spanning a null space of the given kind, and the axis and point used."""
    axis = se3.exp_so3(rng.normal(size=3)) @ [0.0, 0.0, 1.0]
    point = rng.uniform(-0.2, 0.2, size=3)
    translation = np.concatenate([eMc[:3, :3].T @ axis, np.zeros(3)])
    if kind == "one axis":  # hand-eye turns about one axis: translation along it, rotation about it
        return np.column_stack([translation, _rotation_twist_c(eMc, point, axis)]), axis, point
    if kind == "all translations":  # identical hand-eye poses, the rotation known
        return np.vstack([eMc[:3, :3].T, np.zeros((3, 3))]), axis, point
    other = np.concatenate([eMc[:3, :3].T @ rng.normal(size=3), np.zeros(3)])
    return np.column_stack([translation, other, _rotation_twist_c(eMc, point, axis)]), axis, point


def _information_with_null_space(null, prior, small, rng):
    """Data information (6, 6) whose generalised ratios are ``small`` on ``span(null)``, 1 to 100 off it."""
    lower = np.linalg.cholesky(prior)
    inside = np.linalg.qr(lower.T @ null)[0]  # whitened, orthonormal
    outside = np.linalg.svd(np.eye(6) - inside @ inside.T)[0][:, :6 - null.shape[1]]
    whitened = outside @ np.diag(rng.uniform(1.0, 100.0, 6 - null.shape[1])) @ outside.T \
        + inside @ np.diag(small) @ inside.T
    return lower @ whitened @ lower.T


def _priors():
    diagonal = np.diag([1e4] * 3 + [1e3] * 3)
    jacobian = se3.right_jacobian_inverse(np.array([0.01, -0.02, 0.005, 0.2, -0.1, 0.3]))
    return {"diagonal": diagonal, "coupled": jacobian.T @ diagonal @ jacobian}


@pytest.mark.parametrize("prior_name", ["diagonal", "coupled"])
@pytest.mark.parametrize("kind, small", [("one axis", (0.0, 0.0)), ("one axis", (0.01, 0.1)),
                                         ("all translations", (0.0, 0.0, 0.0)),
                                         ("two translations and a rotation", (0.0, 0.0, 0.0)),
                                         ("two translations and a rotation", (0.0, 0.0, 0.05))])
def test_the_basis_depends_on_the_subspace_only(monkeypatch, kind, small, prior_name):
    """The eigen-decomposition fed in another basis of the undetermined subspace (rotated
    inside it, columns permuted, signs flipped): the same directions, to rounding."""
    rng = np.random.default_rng(41)
    prior = _priors()[prior_name]
    eMc = se3.make_pose(se3.exp_so3(np.array([0.3, -1.0, 0.2])), np.array([0.01, 0.1, -0.02]))
    null, _, _ = _null_space(kind, eMc, rng)
    data = _information_with_null_space(null, prior, np.array(small), rng)
    points = rng.uniform(-0.06, 0.06, size=(12, 3))
    reference = unobservable_directions(data, prior, eMc, points)
    original = observability.information_ratios

    def another_basis(data_information, prior_information):
        ratios, vectors = original(data_information, prior_information)
        inside = ratios < UNOBSERVABLE_RATIO
        mixing = np.linalg.qr(rng.normal(size=(inside.sum(), inside.sum())))[0]
        vectors[:, inside] = vectors[:, inside] @ mixing
        order = rng.permutation(6)
        return ratios[order], vectors[:, order] * rng.choice([-1.0, 1.0], 6)

    monkeypatch.setattr(observability, "information_ratios", another_basis)
    for _ in range(5):
        again = unobservable_directions(data, prior, eMc, points)
        assert [d.kind for d in again] == [d.kind for d in reference]
        for a, b in zip(again, reference):
            np.testing.assert_allclose(a.twist, b.twist, atol=1e-9)
            np.testing.assert_allclose(a.axis_direction_e, b.axis_direction_e, atol=1e-9)
            np.testing.assert_allclose(a.axis_point_e, b.axis_point_e, atol=1e-9)
            assert abs(a.information_ratio - b.information_ratio) < 1e-9
    # a basis of the subspace: prior-unit, prior-orthogonal, spanning it, each ratio its Rayleigh quotient
    twists = np.array([d.twist for d in reference]).T
    assert twists.shape == null.shape
    np.testing.assert_allclose(twists.T @ prior @ twists, np.eye(null.shape[1]), atol=1e-9)
    assert np.linalg.matrix_rank(np.column_stack([twists, null]), tol=1e-8) == null.shape[1]
    for d in reference:
        assert abs(d.information_ratio - d.twist @ data @ d.twist) < 1e-9
    kinds = {"one axis": ["translation", "rotation"], "all translations": ["translation"] * 3,
             "two translations and a rotation": ["translation", "translation", "rotation"]}[kind]
    assert [d.kind for d in reference] == kinds


def test_the_canonical_basis_names_the_axes_it_stands_for():
    """Translation along an axis and rotation about it (through a point): those two; all
    three translations undetermined: along the end-effector x, y and z, in that order."""
    rng = np.random.default_rng(42)
    prior = _priors()["diagonal"]
    eMc = se3.make_pose(se3.exp_so3(np.array([0.3, -1.0, 0.2])), np.array([0.01, 0.1, -0.02]))
    points = rng.uniform(-0.06, 0.06, size=(12, 3))
    for _ in range(10):
        null, axis, point = _null_space("one axis", eMc, rng)
        data = _information_with_null_space(null, prior, np.zeros(2), rng)
        translation, rotation = unobservable_directions(data, prior, eMc, points)
        assert translation.kind == "translation" and rotation.kind == "rotation"
        assert abs(translation.axis_direction_e @ axis) > 1 - 1e-9 and abs(rotation.axis_direction_e @ axis) > 1 - 1e-9
        offset = rotation.axis_point_e - point
        assert np.linalg.norm(offset - (offset @ axis) * axis) < 1e-9
        # the sign: the first end-effector axis with at least half the largest component is positive
        for direction in (translation, rotation):
            components = direction.axis_direction_e
            first = np.flatnonzero(np.abs(components) >= 0.5 * np.abs(components).max())[0]
            assert components[first] > 0
    null, _, _ = _null_space("all translations", eMc, rng)
    data = _information_with_null_space(null, prior, np.zeros(3), rng)
    directions = unobservable_directions(data, prior, eMc, points)
    np.testing.assert_allclose([d.axis_direction_e for d in directions], np.eye(3), atol=1e-9)


def test_a_point_undetermined_in_a_plane_is_named_by_the_frame_axes_projected_on_it(rng):
    """The setup points' test uses the camera's canonical basis: a 2-D null space gets the frame's x and y
    when it is the xy plane, and an orthonormal basis of itself, each axis a unit vector, when it is tilted."""
    from camtip.estimation.observability import undetermined_point_axes

    axes = [axis for axis, _ in undetermined_point_axes(np.diag([0.0, 0.0, 1e6]), 0.002)]
    np.testing.assert_allclose(axes, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], atol=1e-12)
    rotation = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    tilted = undetermined_point_axes(rotation @ np.diag([0.0, 0.0, 1e6]) @ rotation.T, 0.002)
    basis = np.array([axis for axis, _ in tilted])
    np.testing.assert_allclose(basis @ basis.T, np.eye(2), atol=1e-9)
    np.testing.assert_allclose(basis @ rotation[:, 2], 0.0, atol=1e-9)  # inside the null space
    assert all(share < 1e-9 for _, share in tilted)
