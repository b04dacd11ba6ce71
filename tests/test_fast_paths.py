"""The fast paths (issue 7) give the answers of the general code they shortcut.

- se3: single-matrix ``exp_se3``, ``log_se3``, ``inverse``, ``skew`` against the batched
  code and against pinocchio, over angles from 1e-9 rad to pi (where series and closed
  forms hand over).
- robust: the closed-form leave-one-out quadratic form against ``np.linalg.pinv``,
  including singular and indefinite matrices (which must take the pinv fallback).
- camera: the eigendecomposition pseudo-inverse step against ``np.linalg.pinv``.
- widget_csv: the vectorised reader against the line-by-line reader.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from camtip import se3
from camtip.estimation.solver import mahalanobis2, pinv_solve as _pinv_solve, quadratic_inverse as _symmetric_quadratic_inverse
from camtip.io import widget_csv
from camtip.simulate import Scenario, simulate

pytestmark = pytest.mark.unit

ANGLES = [0.0, 1e-9, 1e-7, 9.9e-7, 1.01e-6, 1e-5, 1e-3, 0.0999, 0.1001, 0.5, 1.0, 2.0, 3.0, np.pi - 1e-4, np.pi]


def twists(rng: np.random.Generator, angle: float, count: int = 20) -> np.ndarray:
    xi = rng.normal(size=(count, 6))
    axes = xi[:, 3:] / np.linalg.norm(xi[:, 3:], axis=1, keepdims=True)
    xi[:, 3:] = axes * angle
    return xi


@pytest.mark.parametrize("angle", ANGLES)
def test_single_exp_log_match_batched_and_pinocchio(angle):
    rng = np.random.default_rng(int(angle * 1e6) % 2**32)
    for xi in twists(rng, angle):
        single = se3.exp_se3(xi)
        # same formulas batched: a few ulps
        np.testing.assert_allclose(single, se3.exp_se3(xi[None])[0], rtol=0, atol=4e-16 * (1 + np.abs(xi).max()))
        np.testing.assert_allclose(single, pin.exp6(pin.Motion(xi)).homogeneous, rtol=0, atol=1e-13)
        if angle < np.pi - 1e-3:  # at pi the axis sign is a free choice
            log = se3.log_se3(single)
            np.testing.assert_allclose(log, xi, rtol=0, atol=1e-12)
            np.testing.assert_allclose(log, se3.log_se3(single[None])[0], rtol=0, atol=1e-12)
            np.testing.assert_allclose(log, pin.log6(pin.SE3(single)).vector, rtol=0, atol=1e-12)
        else:
            np.testing.assert_allclose(se3.exp_se3(se3.log_se3(single)), single, rtol=0, atol=1e-12)


def test_single_inverse_and_skew_match_batched():
    rng = np.random.default_rng(3)
    poses = se3.exp_se3(rng.normal(size=(30, 6)))
    for pose in poses:
        np.testing.assert_allclose(se3.inverse(pose), se3.inverse(pose[None])[0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(se3.inverse(pose) @ pose, np.eye(4), rtol=0, atol=1e-14)
    for w in rng.normal(size=(10, 3)):
        np.testing.assert_array_equal(se3.skew(w), se3.skew(w[None])[0])
        np.testing.assert_allclose(se3.skew(w) @ np.array([1.0, 2.0, 3.0]), np.cross(w, [1.0, 2.0, 3.0]))


def random_symmetric(rng, count, condition):
    q, _ = np.linalg.qr(rng.normal(size=(count, 3, 3)))
    values = np.stack([np.ones(count), np.full(count, condition ** -0.5), np.full(count, 1 / condition)], axis=1)
    values *= rng.uniform(1e-8, 1e-4, size=(count, 1))
    return np.einsum("nij,nj,nkj->nik", q, values, q)


@pytest.mark.parametrize("condition", [1.0, 1e2, 1e4, 1e8, 1e12, 1e20])
def test_closed_form_quadratic_matches_pinv(condition):
    rng = np.random.default_rng(int(np.log10(condition)))
    matrices = random_symmetric(rng, 200, condition)
    vectors = rng.normal(size=(200, 3)) * 1e-3
    expected = np.einsum("ni,nij,nj->n", vectors, np.linalg.pinv(matrices, rcond=1e-9, hermitian=True), vectors)
    # relative 1e-9 on well-conditioned rows; the rest take pinv itself
    np.testing.assert_allclose(_symmetric_quadratic_inverse(matrices, vectors), expected, rtol=1e-9)


def test_closed_form_quadratic_falls_back_on_singular_and_indefinite_rows():
    rng = np.random.default_rng(5)
    matrices = random_symmetric(rng, 6, 10.0)
    matrices[0] = np.diag([1e-6, 1e-6, 0.0])  # singular: one direction carries no test
    matrices[1] = np.diag([1e-6, -1e-6, 1e-6])  # indefinite
    matrices[2] = np.zeros((3, 3))
    vectors = rng.normal(size=(6, 3)) * 1e-3
    expected = np.einsum("ni,nij,nj->n", vectors, np.linalg.pinv(matrices, rcond=1e-9, hermitian=True), vectors)
    np.testing.assert_allclose(_symmetric_quadratic_inverse(matrices, vectors), expected, rtol=1e-12)


def test_elementwise_mahalanobis_matches_einsum():
    rng = np.random.default_rng(6)
    weights = np.linalg.inv(random_symmetric(rng, 100, 50.0))
    residuals = rng.normal(size=(100, 3)) * 1e-3
    np.testing.assert_allclose(mahalanobis2(residuals, weights),
                               np.einsum("ni,nij,nj->n", residuals, weights, residuals), rtol=1e-12)


@pytest.mark.parametrize("rank", [6, 5, 3, 0])
def test_pinv_solve_matches_numpy_pinv(rank):
    rng = np.random.default_rng(rank)
    basis = rng.normal(size=(6, rank))
    matrix = basis @ basis.T + (1e-14 * np.eye(6) if rank < 6 else 0)
    vector = rng.normal(size=6)
    np.testing.assert_allclose(_pinv_solve(matrix, vector),
                               np.linalg.pinv(matrix, rcond=1e-12, hermitian=True) @ vector,
                               rtol=1e-9, atol=1e-12 * np.abs(vector).max())


def test_vectorised_csv_reader_equals_the_line_reader(tmp_path):
    """Same arrays bit for bit, same warnings in the same order, on a file mixing both paths."""
    simulation = simulate(Scenario(measurements=300), np.random.default_rng(8))
    path = tmp_path / "m.csv"
    widget_csv.write_measurements(path, simulation.measurements, header="mixed")
    lines = path.read_text().splitlines()
    lines[5] = lines[5].replace(",", " , ")  # not the widget's exact form: the slow path
    fields = lines[9].split(",")
    fields[1] = "0.25"  # outside +-0.1 m: a warning
    lines[9] = ",".join(fields)
    fields = lines[12].split(",")
    fields[8:12] = [repr(1.0002 * float(v)) for v in fields[8:12]]  # normalised with a warning
    lines[12] = ",".join(fields)
    lines.insert(20, "   # indented comment\r")
    path.write_text("\n".join(lines) + "\n")
    fast = widget_csv.read_measurements(path)

    warnings, offsets, poses = [], [], []
    for number, raw in enumerate(path.read_text().split("\n"), start=1):
        text = raw.strip()
        if text and not text.startswith("#"):
            offset, pose, _ = widget_csv.parse_line_tagged(text, str(path), number, warnings)
            offsets.append(offset)
            poses.append(pose)
    np.testing.assert_array_equal(fast.offsets, np.array(offsets))
    np.testing.assert_array_equal(fast.cMo, np.array(poses))
    assert fast.warnings == warnings and len(warnings) == 2
    assert fast.sources[20] == (str(path), 23)
