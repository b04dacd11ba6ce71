"""Tests of camtip.report (figures and report.md) and of ``camtip solve --report``."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from camtip.api import simulate_to_directory, solve
from camtip.cli import main
from camtip.report.document import FIGURES, write_report
from file_fixtures import png_size
from camtip.simulate import Scenario

pytestmark = pytest.mark.end_to_end

SRC = Path(__file__).resolve().parents[1] / "src"


@pytest.fixture(scope="module")
def gross(tmp_path_factory):
    """A simulated dataset with 2 gross errors, its calibration and its report."""
    folder = tmp_path_factory.mktemp("gross")
    files = simulate_to_directory(folder / "data", seed=3, scenario=Scenario(gross_errors=2))
    result = solve([files.measurements], files.setup)
    assert len(result.diagnostics.outliers) >= 1  # the dataset exercises the rejected-measurement marks
    return result, write_report(result, folder / "report")


def test_every_figure_is_a_png_of_at_least_400x300(gross):
    _, files = gross
    # a points result: every figure but those of robot poses (spread) and images
    assert list(files.figures) == [name for name, *_ in FIGURES if name not in ("spread", "reprojection", "worst_image")]
    for path in files.figures.values():
        width, height = png_size(path)
        assert width >= 400 and height >= 300, (path, width, height)


def test_no_temporary_file_is_left_behind(gross):
    _, files = gross
    assert sorted(p.name for p in files.directory.iterdir()) == sorted(
        [p.name for p in files.figures.values()] + ["report.md"])


def test_document_names_the_figures_and_states_the_result_with_pm(gross):
    result, files = gross
    text = files.document.read_text()
    for path in files.figures.values():
        assert f"]({path.name})" in text
    x, y, z = 1e3 * result.camera.aMb[:3, 3]
    assert f"{x:+.2f} ± " in text and f"{z:+.2f} ± " in text
    tip = 1e3 * result.tooltip.in_end_effector
    assert f"{tip[1]:+.2f} ± " in text
    assert "<origin xyz=" in text and "tip_offset_x:=" in text and "camera:\n  x:" in text


def test_document_names_each_rejected_measurement_and_why(gross):
    result, files = gross
    text = files.document.read_text()
    rows = {int(line.split("|")[1]): line for line in text.splitlines() if line.startswith("| ") and
            line.split("|")[1].strip().isdigit()}
    assert len(rows) == len(result.measurements)
    for i, row in rows.items():
        if i in result.diagnostics.outliers:
            assert "**rejected**" in row and f"χ² {result.diagnostics.mahalanobis2[i]:.1f} > " in row
        else:
            assert row.rstrip().endswith("| used |")
    for warning in result.diagnostics.warnings:
        assert f"- {warning}" in text


def test_residual_band_uses_the_noise_model(gross):
    from camtip.noise import hole_covariances

    result, _ = gross
    setup = result.setup
    expected = hole_covariances(result.measurements.cMo, setup.hole_in_part, setup.localization_noise,
                                setup.offset_resolution_m)
    np.testing.assert_allclose(result.diagnostics.residual_covariances["hole_in_camera"], expected)


def test_report_folder_that_is_a_file_is_bad_input(gross, tmp_path):
    from camtip.errors import InputError

    result, _ = gross
    blocker = tmp_path / "taken"
    blocker.write_text("")
    with pytest.raises(InputError):
        write_report(result, blocker)


def test_solve_report_from_the_command_line(tmp_path, capsys):
    files = simulate_to_directory(tmp_path / "data", seed=5, scenario=Scenario(measurements=6))
    report = tmp_path / "out" / "report"
    assert main(["solve", str(files.measurements), "--setup", str(files.setup), "--report", str(report)]) == 0
    assert (report / "report.md").is_file()
    assert f"wrote {report / 'report.md'}" in capsys.readouterr().out


def test_solve_with_a_bad_report_folder_exits_2_and_writes_nothing(tmp_path, capsys):
    files = simulate_to_directory(tmp_path / "data", seed=5, scenario=Scenario(measurements=6))
    blocker = tmp_path / "taken"
    blocker.write_text("")
    json_path = tmp_path / "result.json"
    status = main(["solve", str(files.measurements), "--setup", str(files.setup), "--json", str(json_path),
                   "--report", str(blocker)])
    assert status == 2 and not json_path.exists()
    assert "report folder is a file" in capsys.readouterr().err
    inputs_folder = files.measurements.parent  # a report named like an input is refused too
    (inputs_folder / "report.md").write_text("keep me")
    assert main(["solve", str(files.measurements), str(inputs_folder / "report.md"), "--setup", str(files.setup),
                 "--report", str(inputs_folder)]) == 2
    assert "refusing to overwrite an input" in capsys.readouterr().err
    assert (inputs_folder / "report.md").read_text() == "keep me"


def test_solve_without_report_does_not_import_matplotlib(tmp_path):
    files = simulate_to_directory(tmp_path / "data", seed=5, scenario=Scenario(measurements=6))
    code = ("import sys, camtip.cli; status = camtip.cli.main(['solve', sys.argv[1], '--setup', sys.argv[2]]); "
            "print('MPL', 'matplotlib' in sys.modules, status)")
    run = subprocess.run([sys.executable, "-c", code, str(files.measurements), str(files.setup)],
                         capture_output=True, text=True, env={"PYTHONPATH": str(SRC)}, check=True)
    assert run.stdout.strip().splitlines()[-1] == "MPL False 0"
