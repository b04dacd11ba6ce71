"""Regenerate the hostile-input battery (run once; the files are kept in git).

    cd <repo> && PYTHONPATH=src python tests/data/hostile/make_hostile.py

``good.csv``/``good_setup.yaml`` are a simulated 12-measurement calibration (seed 3); every
other file breaks (``bad_*``, ``setup_bad_*``) or stretches (``ok_*``, ``setup_ok_*``) one
thing. ``CASES`` in ``tests/test_hostile.py`` says what each must produce.
"""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np

from camtip.api import simulate_to_directory
from camtip.simulate import Scenario

HERE = Path(__file__).resolve().parent


def write(name: str, text: str | bytes) -> None:
    path = HERE / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_bytes(text.encode("utf-8"))


def replace_field(line: str, index: int, value: str) -> str:
    fields = line.split(",")
    fields[index] = value
    return ",".join(fields)


def main() -> None:
    tmp = HERE / "_tmp"
    files = simulate_to_directory(tmp, seed=3, scenario=Scenario(measurements=12))
    csv = files.measurements.read_text()
    setup = files.setup.read_text()
    for path in tmp.iterdir():
        path.unlink()
    tmp.rmdir()
    lines = csv.splitlines()  # line 1 is a comment, measurements on lines 2..13
    assert len(lines) == 13
    write("good.csv", csv)
    write("good_setup.yaml", setup)

    def with_line(number: int, new: str) -> str:
        copy = list(lines)
        copy[number - 1] = new
        return "\n".join(copy) + "\n"

    # --- measurement files that must be refused (exit 2, file and line named)
    write("bad_empty.csv", "")
    write("bad_only_comments.csv", "# nothing measured yet\n\n# still nothing\n")
    write("bad_wrong_tag.csv", with_line(4, lines[3].replace("offsets,", "offset,")))
    write("bad_wrong_tag_cmo.csv", with_line(3, lines[2].replace(",cMo,", ",CMO,")))
    write("bad_short_line.csv", with_line(6, ",".join(lines[5].split(",")[:9])))
    write("bad_extra_number.csv", with_line(5, lines[4] + "0.5,"))
    write("bad_not_a_number.csv", with_line(7, replace_field(lines[6], 2, "0.0x1")))
    write("ok_unicode_whitespace.csv", with_line(9, lines[8].replace(",", ",\u2028", 3)))
    write("bad_empty_field.csv", with_line(2, replace_field(lines[1], 1, "")))
    write("bad_nan.csv", with_line(8, replace_field(lines[7], 6, "NaN")))
    write("bad_inf.csv", with_line(9, replace_field(lines[8], 3, "-inf")))
    write("bad_overflow.csv", with_line(10, replace_field(lines[9], 5, "1e999")))
    write("bad_huge.csv", with_line(11, replace_field(lines[10], 5, "1e300")))
    write("bad_underscore.csv", with_line(12, replace_field(lines[11], 1, "1_0")))
    write("bad_unicode_digits.csv", with_line(13, replace_field(lines[12], 2, "\u0660.\u0660\u0661")))
    write("bad_zero_quaternion.csv", with_line(5, ",".join(lines[4].split(",")[:8] + ["0", "0", "0", "0", ""])))
    q = np.array([float(v) for v in lines[5].split(",")[8:12]]) * 1.5
    write("bad_far_quaternion.csv",
          with_line(6, ",".join(lines[5].split(",")[:8] + [repr(float(v)) for v in q] + [""])))
    write("bad_commas_only.csv", with_line(3, ",,,,,,,,,,,,"))
    rng = random.Random(7)
    write("bad_binary.csv", bytes(rng.randrange(256) for _ in range(600)) + b"\x00")
    write("bad_latin1.csv", with_line(4, "# caf\xe9 " + lines[3]).encode("utf-8").replace("\xe9".encode(), b"\xe9"))
    write("bad_utf16.csv", csv.encode("utf-16"))
    (HERE / "bad_a_directory.csv").mkdir(exist_ok=True)
    (HERE / "bad_a_directory.csv" / ".keep").write_text("a directory where a file is expected\n")

    # --- measurement files that must be read normally
    write("ok_crlf.csv", csv.replace("\n", "\r\n"))
    write("ok_bom.csv", "\ufeff" + csv)
    write("ok_cr_only.csv", csv.replace("\n", "\r"))
    write("ok_odd_separators.csv", csv.replace("# camtip", "# \u2028 \x0c camtip", 1))
    write("ok_comments_blanks.csv", "# widget session\n\n" + "\n".join(
        ("  " + line + "  " if i % 3 == 0 else line) + ("\n# a comment\n" if i == 5 else "")
        for i, line in enumerate(lines)) + "\n\n")
    write("ok_no_trailing_comma.csv", "\n".join(line.rstrip(",") for line in lines) + "\n")
    write("ok_spaces.csv", "\n".join(line.replace(",", " , ") if not line.startswith("#") else line
                                     for line in lines) + "\n")
    q = np.array([float(v) for v in lines[2].split(",")[8:12]]) * (1 + 5e-4)
    write("ok_near_unit_quaternion.csv",
          with_line(3, ",".join(lines[2].split(",")[:8] + [repr(float(v)) for v in q] + [""])))

    # --- setup files that must be refused
    setup_lines = setup.splitlines()
    write("setup_bad_syntax.yaml", setup.replace("translation_m: 0.01", "translation_m: [0.01"))
    write("setup_bad_missing_key.yaml", setup.replace("hole_in_part:\n- 0.1075\n- 0.0\n- 1.32\n", ""))
    write("setup_bad_unknown_key.yaml", setup.replace("hole_in_part:", "hole_in_prat:"))
    write("setup_bad_wrong_shape.yaml", setup.replace("- 0.0\n- 1.32\n", "- 1.32\n", 1))
    write("setup_bad_camera_not_mapping.yaml",
          setup[:setup.index("camera_nominal:")] + "camera_nominal: [0.0023, 0.1175, -0.0101]\n"
          + setup[setup.index("prior_std:"):])
    write("setup_bad_quoted_number.yaml", setup.replace("- 0.1075", "- '0.1075'"))
    write("setup_bad_nan.yaml", setup.replace("- 1.32", "- .nan"))
    write("setup_bad_zero_quaternion.yaml", _replace_quaternion(setup, "[0.0, 0.0, 0.0, 0.0]"))
    write("setup_bad_both_orientations.yaml",
          setup.replace("  quaternion_xyzw:", "  rpy: [-0.0128, -1.0544, -1.5579]\n  quaternion_xyzw:"))
    write("setup_bad_list_document.yaml", "- hole_in_part: [0.1075, 0.0, 1.32]\n")
    write("setup_bad_empty.yaml", "# nothing here\n")
    write("setup_bad_tabs.yaml", setup.replace("  translation_m: 0.01", "\ttranslation_m: 0.01"))
    write("setup_bad_duplicate_key.yaml", setup + "hole_in_part: [0.0, 0.0, 1.0]\n")
    write("setup_bad_negative_noise.yaml", setup.replace("  rotation_rad: 0.0035", "  rotation_rad: -0.0035"))
    write("setup_bad_zero_prior.yaml", setup.replace("  translation_m: 0.01", "  translation_m: 0"))
    write("setup_bad_bigint.yaml", setup.replace("- 1.32", "- 1" + "0" * 400))
    write("setup_bad_deep.yaml", "hole_in_part: " + "[" * 3000 + "]" * 3000 + "\n")
    write("setup_bad_binary.yaml", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
    anchors = ["&l0 [1, 1, 1, 1, 1, 1, 1, 1, 1]"] + [
        f"&l{i} [{', '.join([f'*l{i - 1}'] * 9)}]" for i in range(1, 9)]
    write("setup_bad_alias_bomb.yaml",
          setup.replace("hole_in_part:\n- 0.1075\n- 0.0\n- 1.32\n", "hole_in_part: [" + ", ".join(anchors) + "]\n"))
    write("setup_bad_robot_model_scalar.yaml", setup + "robot_model: 5\n")
    assert len(setup_lines) > 5

    # --- setup files that must be read normally
    write("setup_ok_bom_crlf.yaml", "\ufeff" + setup.replace("\n", "\r\n"))
    write("setup_ok_exponent.yaml", setup.replace("offset_resolution_m: 0.001", "offset_resolution_m: 1e-3"))


def _replace_quaternion(setup: str, value: str) -> str:
    start = setup.index("  quaternion_xyzw:")
    end = setup.index("prior_std:")
    return setup[:start] + f"  quaternion_xyzw: {value}\n" + setup[end:]


if __name__ == "__main__":
    main()
