"""Tests of camtip.report (figures and report.md) and of ``camtip solve --report``."""

from __future__ import annotations

import base64
import struct
import subprocess
import sys
from html.parser import HTMLParser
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
        [p.name for p in files.figures.values()] + ["report.md", "report.html"])


class _Page(HTMLParser):
    """What a browser would show of report.html: images (src), tables (rows of cell texts), links."""

    def __init__(self):
        super().__init__()
        self.images, self.tables, self.links = [], [], []
        self._row = self._cell = None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img":
            self.images.append(attrs["src"])
        elif tag in ("link", "script", "a") and (attrs.get("href") or attrs.get("src")):
            self.links.append(attrs.get("href") or attrs.get("src"))
        elif tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self._row = []
        elif tag in ("td", "th"):
            self._cell = ""

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self._row.append(self._cell.strip())
            self._cell = None
        elif tag == "tr":
            self.tables[-1].append(self._row)


def parse_page(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(encoding="utf-8"))
    page.close()
    return page


def test_html_page_embeds_every_figure_and_holds_the_tables(gross):
    result, files = gross
    page = parse_page(files.page)
    prefix = "data:image/png;base64,"
    assert all(src.startswith(prefix) for src in page.images) and not page.links  # nothing read from elsewhere
    embedded = [base64.b64decode(src[len(prefix):]) for src in page.images]
    assert embedded == [path.read_bytes() for path in files.figures.values()]  # each figure, in order
    result_table, measurement_table = page.tables
    x = 1e3 * result.camera.aMb[0, 3]
    assert result_table[0][0] == "estimate (± 1σ)" and result_table[1][1].startswith(f"{x:+.2f} ± ")
    assert len(measurement_table) == 1 + len(result.measurements)
    for i, row in enumerate(measurement_table[1:]):
        assert row[0] == str(result.numbers[i])
        assert row[-1].startswith("rejected") if i in result.diagnostics.outliers else row[-1] == "used"


def test_html_page_is_the_document_escaped(gross):
    _, files = gross
    text = files.page.read_text(encoding="utf-8")
    assert "<origin xyz=" not in text and "&lt;origin xyz=" in text  # the URDF snippet is shown, not parsed
    assert "**" not in text and "|---|" not in text and "![" not in text  # no Markdown left raw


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
    assert (report / "report.md").is_file() and (report / "report.html").is_file()
    out = capsys.readouterr().out
    assert f"wrote {report / 'report.md'}" in out and f"wrote {report / 'report.html'}" in out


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


@pytest.fixture(scope="module")
def eye_to_hand(tmp_path_factory):
    """An eye-to-hand calibration from pose files, without a setup (no prior on the camera)."""
    from camtip.api import handeye, simulate_eye_to_hand_to_directory

    folder = tmp_path_factory.mktemp("e2h")
    simulate_eye_to_hand_to_directory(folder, seed=6, poses=12)
    return handeye(folder, configuration="eye_to_hand")


def drawn(monkeypatch, draw, result, tmp_path):
    """The matplotlib Figure that ``draw`` saves (rendered, so that text extents are known)."""
    from camtip.report import figures

    captured = []
    monkeypatch.setattr(figures, "save_png", lambda figure, path: captured.append(figure) or Path(path))
    draw(result, tmp_path / "figure.png")
    (figure,) = captured
    figure.canvas.draw()
    return figure


def texts(figure) -> list[str]:
    return [t.get_text() for t in figure.findobj(lambda a: hasattr(a, "get_text") and a.get_visible())]


def test_uncertainty_figure_of_a_hand_eye_marks_z_the_optical_depth(monkeypatch, eye_to_hand, tmp_path):
    from camtip.report.figures import uncertainty_figure

    figure = drawn(monkeypatch, uncertainty_figure, eye_to_hand, tmp_path)
    ticks = [t.get_text() for ax in figure.axes[:2] for t in ax.get_xticklabels()]
    assert ticks == ["x", "y", "z\n(depth)"] * 2  # the optical frame looks along z


def test_uncertainty_figure_of_a_tooltip_calibration_marks_x_the_depth(monkeypatch, gross, tmp_path):
    from camtip.report.figures import uncertainty_figure

    figure = drawn(monkeypatch, uncertainty_figure, gross[0], tmp_path)
    ticks = [t.get_text() for ax in figure.axes[:2] for t in ax.get_xticklabels()]
    assert ticks == ["x\n(depth)", "y", "z"] * 2  # ref_camera_link looks along x
    assert any("prior (mounting tolerance)" in t for t in texts(figure))  # the setup's prior is drawn
    assert "eMc_true = eMc·exp(ξ)" in figure.get_suptitle()


def test_uncertainty_figure_of_eye_to_hand_says_bMc_and_draws_no_prior_it_did_not_have(monkeypatch, eye_to_hand,
                                                                                         tmp_path):
    from camtip.report.figures import uncertainty_figure

    figure = drawn(monkeypatch, uncertainty_figure, eye_to_hand, tmp_path)
    assert "bMc_true = bMc·exp(ξ)" in figure.get_suptitle() and "no prior" in figure.get_suptitle()
    words = texts(figure)
    assert not any("prior (mounting tolerance)" in t for t in words)
    directions = [t.get_text() for t in figure.axes[2].get_yticklabels()]
    assert len(directions) == 6 and all(" b(" in d for d in directions)  # directions in the base frame


@pytest.mark.parametrize("name", ["uncertainty_figure", "spread_figure", "outlier_test_figure"])
def test_no_text_of_a_hand_eye_figure_is_clipped(monkeypatch, eye_to_hand, tmp_path, name):
    from camtip.report import figures

    figure = drawn(monkeypatch, getattr(figures, name), eye_to_hand, tmp_path)
    renderer, frame = figure.canvas.get_renderer(), figure.bbox
    labels = [figure._suptitle, *figure.texts]
    for ax in figure.axes:
        labels += [ax.title, ax.xaxis.label, ax.yaxis.label, *ax.texts]
        labels += ax.get_legend().get_texts() if ax.get_legend() else []
    for text in labels:  # tick labels are left out: matplotlib keeps those of ticks beyond the view
        if text is not None and text.get_visible() and text.get_text().strip():
            box = text.get_window_extent(renderer)
            assert box.x0 >= frame.x0 - 1 and box.x1 <= frame.x1 + 1, f"{text.get_text()!r} leaves the figure"


def test_document_without_a_prior_does_not_caption_one(eye_to_hand, gross):
    from camtip.report.document import format_document

    without = format_document(eye_to_hand, {"uncertainty": Path("uncertainty.png")})
    assert "Posterior uncertainty" in without and "before (grey, the mounting tolerance)" not in without
    with_prior = format_document(gross[0], {"uncertainty": Path("uncertainty.png")})
    assert "Prior against posterior" in with_prior
