"""One result for every kind: exit 3 when not determined, typed warnings, one JSON schema and its reader."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest

import camtip.api
from camtip.cli import main
from camtip.io.result_json import result_to_dict, write_result_json
from camtip.io.result_reader import read_result_json
from camtip.io.visp_yaml import write_pose_vector
from camtip.result import Calibration, CalibrationWarning, PointEstimate
from camtip.report.summary import format_summary
from camtip.simulate import simulate_hand_eye

pytestmark = pytest.mark.end_to_end

ROOT = Path(__file__).resolve().parents[1]
ROBOT = ROOT / "examples" / "robot"
UR10E = ROOT / "examples" / "ur10e"
SCHEMA1 = Path(__file__).resolve().parent / "data" / "schema1"


def _robot_flags(out: Path) -> list[str]:
    return ["--write-urdf", str(out / "cell.urdf"), "--write-camera-yaml", str(out / "camera.yaml"),
            "--write-xacro-args", str(out / "tip.txt"), "--write-tf-command", str(out / "tf.sh")]


def _robot_files(out: Path) -> list[Path]:
    return [out / name for name in ("cell.urdf", "camera.yaml", "tip.txt", "tf.sh")]


@pytest.fixture(scope="module")
def same_offsets(tmp_path_factory) -> Path:
    """The robot example's lines with every offset set to the first: the camera rotation is undetermined."""
    lines = [line for line in (ROBOT / "measurements.csv").read_text().splitlines()
             if line.startswith("offsets,")]
    first = lines[0].split(",")[1:4]
    rows = [",".join(["offsets", *first, *line.split(",")[4:]]) for line in lines]
    path = tmp_path_factory.mktemp("same") / "same.csv"
    path.write_text("\n".join(rows) + "\n")
    return path


def test_undetermined_solve_exits_3_writes_no_robot_model_but_the_json_and_the_report(same_offsets, tmp_path,
                                                                                       capsys):
    out = tmp_path / "out"
    out.mkdir()
    status = main(["solve", str(same_offsets), "--setup", str(ROBOT / "setup.yaml"), "--json", str(out / "r.json"),
                   "--report", str(out / "report"), *_robot_flags(out)])
    printed = capsys.readouterr().out
    assert status == 3
    assert not any(path.exists() for path in _robot_files(out))
    assert printed.splitlines()[2].startswith("NOT DETERMINED")  # near the top, with the reasons
    assert "rotation of the camera" in printed.splitlines()[3] and "<origin" not in printed
    assert "not written (the data do not determine the answer): " + str(out / "cell.urdf") in printed
    document = json.loads((out / "r.json").read_text())
    assert document["determined"] is False and document["undetermined_reasons"]
    assert {d["kind"] for d in document["unobservable"]} == {"rotation"}
    assert not {"camera_joint_origin", "xacro_args", "robot_model"} & set(document)
    report = (out / "report" / "report.md").read_text()
    assert "NOT DETERMINED" in report and "<origin" not in report


def test_the_library_refuses_to_write_an_undetermined_result_into_the_model(same_offsets, tmp_path):
    from camtip.errors import NotDeterminedError

    result = camtip.api.solve([same_offsets], ROBOT / "setup.yaml")
    assert not result.determined and result.robot_outputs is None
    with pytest.raises(NotDeterminedError) as info:
        camtip.api.write_robot_model(result, tmp_path / "cell.urdf")
    assert info.value.exit_status == 3 and not (tmp_path / "cell.urdf").exists()


def _rejecting(monkeypatch, change):
    """``calibrate``, as ``camtip solve`` and ``camtip handeye`` call it, with its result's diagnostics changed by
    ``change``."""
    import camtip.commands.handeye
    import camtip.commands.solve

    real = camtip.commands.solve.calibrate

    def calibrate(measurements, setup, **options):
        result = real(measurements, setup, **options)
        change(result.diagnostics)
        return result

    for command in (camtip.commands.solve, camtip.commands.handeye):
        monkeypatch.setattr(command, "calibrate", calibrate)


REJECTED = "the camera lies 52 times the mounting tolerance from camera_nominal and the whole-fit test fails"
CHANGES = {"fit_rejected": (lambda d: setattr(d, "fit_rejected", REJECTED), REJECTED),
           "not converged": (lambda d: setattr(d, "converged", False), "the fit did not converge")}


@pytest.mark.parametrize("case", list(CHANGES))
def test_a_fit_that_cannot_be_right_exits_3_with_its_reason(monkeypatch, tmp_path, capsys, case):
    change, reason = CHANGES[case]
    _rejecting(monkeypatch, change)
    out = tmp_path / "out"
    out.mkdir()
    status = main(["solve", str(ROBOT / "measurements.csv"), "--setup", str(ROBOT / "setup.yaml"),
                   "--json", str(out / "r.json"), *_robot_flags(out)])
    printed = capsys.readouterr().out
    assert status == 3 and not any(path.exists() for path in _robot_files(out))
    assert printed.splitlines()[2].startswith("NOT DETERMINED") and reason in printed.splitlines()[3]
    document = json.loads((out / "r.json").read_text())
    assert document["determined"] is False and any(reason in r for r in document["undetermined_reasons"])


@pytest.fixture(scope="module")
def pose_folder(tmp_path_factory) -> Path:
    """Ten hand-eye pose pairs, files numbered from 20."""
    folder = tmp_path_factory.mktemp("handeye") / "poses"
    folder.mkdir()
    sim = simulate_hand_eye(10, np.random.default_rng(6))
    for k in range(10):
        write_pose_vector(folder / f"pose_fPe_{k + 20}.yaml", sim.bMe[k])
        write_pose_vector(folder / f"pose_cPo_{k + 20}.yaml", sim.cMo[k])
    return folder


def test_a_rejected_handeye_fit_exits_3_without_a_joint_origin(monkeypatch, pose_folder, tmp_path, capsys):
    assert main(["handeye", str(pose_folder)]) == 0
    capsys.readouterr()
    _rejecting(monkeypatch, CHANGES["fit_rejected"][0])
    assert main(["handeye", str(pose_folder), "--json", str(tmp_path / "h.json")]) == 3
    printed = capsys.readouterr().out
    assert "NOT DETERMINED" in printed and REJECTED in printed and "<origin" not in printed
    document = json.loads((tmp_path / "h.json").read_text())
    assert document["determined"] is False and "camera_joint_origin" not in document


def test_one_line_with_cross_validation_says_leave_one_out_was_skipped(tmp_path, capsys):
    line = next(x for x in (UR10E / "measurements.csv").read_text().splitlines() if x.startswith("offsets,"))
    (tmp_path / "one.csv").write_text(line + "\n")
    status = main(["solve", str(tmp_path / "one.csv"), "--setup", str(UR10E / "setup.yaml"), "--cross-validate",
                   "--json", str(tmp_path / "r.json")])
    printed = capsys.readouterr()
    # one line leaves the camera rotation undetermined: 3, not the internal error (1) it was
    assert status == 3 and "internal error" not in printed.err
    document = json.loads((tmp_path / "r.json").read_text())
    index = document["warning_codes"].index("cross_validation")
    assert document["warnings"][index].startswith("leave-one-out skipped")
    assert "leave-one-out skipped" in printed.out


@pytest.fixture(scope="module")
def points_result():
    return camtip.api.solve([UR10E / "measurements.csv"], UR10E / "setup.yaml")


@pytest.mark.unit
def test_no_plain_string_enters_the_warnings(points_result):
    diagnostics = points_result.diagnostics
    count = len(diagnostics.warnings)
    for add in (lambda w: w.append("text"), lambda w: w.extend(["text"]), lambda w: w.insert(0, "text"),
                lambda w: w.__iadd__(["text"]), lambda w: w.__setitem__(0, "text")):
        with pytest.raises(TypeError, match="CalibrationWarning"):
            add(diagnostics.warnings)
    with pytest.raises(TypeError):
        diagnostics.warnings = ["text"]
    assert len(diagnostics.warnings) == count
    warning = diagnostics.warnings.add("input", "a note")
    assert isinstance(warning, CalibrationWarning) and diagnostics.warnings[-1].code == "input"
    assert pickle.loads(pickle.dumps(diagnostics)).warnings == diagnostics.warnings
    diagnostics.warnings.pop()


def test_setup_points_in_the_json_and_the_summary(points_result):
    nominal = np.array(points_result.setup.hole_in_part)
    point = PointEstimate("hole_in_part", "part", nominal, nominal + [0.004, -0.002, 0.0],
                          np.diag([1e-6, 4e-6, 9e-6]), 0.01)
    points_result.setup_points.append(point)
    try:
        entry = result_to_dict(points_result)["setup_points"]["hole_in_part"]
        text = format_summary(points_result)
    finally:
        points_result.setup_points.clear()
    assert entry["frame"] == "part" and entry["nominal"] == nominal.tolist()
    np.testing.assert_allclose(entry["std"], [0.001, 0.002, 0.003])
    np.testing.assert_allclose(entry["value"], point.value)
    assert np.array(entry["covariance"]).shape == (3, 3)
    line = next(x for x in text.splitlines() if "hole_in_part (part frame)" in x)
    assert f"{1e3 * point.value[0]:+.2f} ± 1.00" in line and f"{1e3 * point.value[2]:+.2f} ± 3.00" in line
    assert "moved +4.00  -2.00  +0.00 mm from the setup's value (4.47 mm, 0.4 x its tolerance)" in text


def _read_back(result, path: Path):
    write_result_json(path, result)
    return json.loads(path.read_text()), read_result_json(path)


def test_one_reader_reads_a_solve_and_a_handeye_json(points_result, pose_folder, tmp_path):
    handeye = camtip.api.handeye(pose_folder)
    fused = camtip.api.solve([ROBOT / "plan_lines.csv"], ROBOT / "setup.yaml",
                             robot_poses_path=ROBOT / "plan.json")
    for result, name in ((points_result, "points"), (fused, "fused"), (handeye, "handeye")):
        document, stored = _read_back(result, tmp_path / f"{name}.json")
        assert document["schema_version"] == 2 and stored.schema_version == 2
        assert isinstance(stored, Calibration) and isinstance(result, Calibration)  # what verify takes
        assert stored.kind == result.kind == document["kind"] and stored.determined is result.determined
        np.testing.assert_allclose(stored.camera.aMb, result.camera.aMb, atol=1e-12)
        np.testing.assert_allclose(stored.camera.covariance, result.camera.covariance, rtol=1e-12, atol=1e-30)
        assert stored.outliers == result.outlier_numbers == document["outliers"]
        if result.target is None:
            assert stored.target is None and "target_in_base" not in document
        else:
            np.testing.assert_allclose(stored.target.aMb, result.target.aMb, atol=1e-12)
            assert stored.target.child == result.target.child
        if result.tooltip is None:
            assert stored.tooltip_in_end_effector is None and "residuals_m" not in document
        else:
            np.testing.assert_allclose(stored.tooltip_nominal, result.setup.tooltip_nominal)
            assert np.array(document["residuals_m"]).shape == (len(result.measurements), 3)
    assert document["outliers"] == [] and [m["number"] for m in document["measurements"]] == list(range(20, 30))


@pytest.mark.unit
@pytest.mark.parametrize("name, kind", [("points", "points"), ("fused_robot", "fused"), ("handeye", "handeye")])
def test_the_reader_still_reads_schema_1(name, kind):
    document = json.loads((SCHEMA1 / f"{name}.json").read_text())
    stored = read_result_json(SCHEMA1 / f"{name}.json")
    assert stored.schema_version == 1 and stored.kind == kind
    np.testing.assert_allclose(stored.camera.aMb, document["camera_in_end_effector"]["matrix"])
    assert stored.outliers == document["outliers"]
    if kind == "handeye":
        assert stored.tooltip_in_end_effector is None and stored.target.child == "target"
    else:
        tip = np.array(document["tooltip_in_end_effector"])
        np.testing.assert_allclose(stored.tooltip_nominal, tip - list(document["xacro_args"].values()))
    if kind == "fused":  # schema 1 named the part part_in_base
        np.testing.assert_allclose(stored.target.aMb, document["part_in_base"]["matrix"])


def test_handeye_report_takes_the_degrees_of_freedom_from_the_result(pose_folder, tmp_path, capsys):
    assert main(["handeye", str(pose_folder), "--report", str(tmp_path / "report")]) == 0
    text = (tmp_path / "report" / "report.md").read_text()
    assert "| χ² (6 dof) |" in text and "The leave-one-out χ² (6 degrees of freedom" in text
    assert "3 dof" not in text.split("## The summary")[0]


def test_lines_solved_with_the_poses_of_another_plan_exit_3_and_write_no_joint(tmp_path, capsys):
    """Issue 20's mismatched case: lines simulated with --seed 3 --measurements 4, solved with the robot poses
    of examples/robot's 4-pose plan they were not taken at: the fit cannot be right (it does not converge, the
    camera lands ~50 mounting tolerances away with a failed whole-fit test): exit 3, no URDF, determined false."""
    assert main(["simulate", "--out", str(tmp_path / "sim"), "--seed", "3", "--measurements", "4"]) == 0
    out = tmp_path / "out"
    out.mkdir()
    status = main(["solve", str(tmp_path / "sim" / "measurements.csv"), "--setup", str(ROBOT / "setup.yaml"),
                   "--robot-poses", str(ROBOT / "plan.json"), "--json", str(out / "result.json"), *_robot_flags(out)])
    printed = capsys.readouterr().out
    assert status == 3, printed
    assert not any(path.exists() for path in _robot_files(out))
    document = json.loads((out / "result.json").read_text())
    assert document["determined"] is False
    assert any("mounting tolerance" in reason or "did not converge" in reason
               for reason in document["undetermined_reasons"])
    assert "model_mismatch" in document["warning_codes"]


@pytest.mark.parametrize("example", ["ur10e", "robot"])
def test_the_shipped_examples_are_determined_and_pass_the_whole_fit_test(example, tmp_path):
    out = tmp_path / "result.json"
    folder = ROOT / "examples" / example
    assert main(["solve", str(folder / "measurements.csv"), "--setup", str(folder / "setup.yaml"),
                 "--json", str(out)]) == 0
    document = json.loads(out.read_text())
    assert document["determined"] is True and document["noise"]["fit_test"]["passed"] is True
    assert "model_mismatch" not in document["warning_codes"]
