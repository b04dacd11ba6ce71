"""The targets of the board commands (``handeye``, ``intrinsics``, ``plan --board-views``) and the
``camtip handeye`` line that reads a folder of them."""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError


def handeye_command(board, folder: str = "DIR", *, setup: str | Path | None = "DIR/setup.yaml",
                    camera: str | Path | None = None, target: str | Path | None = None) -> str:
    """The ``camtip handeye`` line that reads a board-view folder: :func:`handeye_arguments` joined by spaces."""
    return " ".join(handeye_arguments(board, folder, setup=setup, camera=camera, target=target))


def handeye_arguments(board, folder: str = "DIR", *, setup: str | Path | None = "DIR/setup.yaml",
                      camera: str | Path | None = None, target: str | Path | None = None) -> list[str]:
    """The words of the ``camtip handeye`` line that reads a board-view folder: every option the target needs.

    Parameters
    ----------
    board : camtip.vision.boards.BoardSpec
        Its options (:func:`camtip.vision.boards.board_options`) become ``--board-size``, ``--square``,
        ``--spacing``, ``--asymmetric``, ... as ``camtip handeye --board`` takes them.
    folder : str
    setup, camera : path, optional
        ``--setup`` and ``--camera`` (the intrinsics); left out when None.
    target : path, optional
        An AprilGrid's Kalibr target YAML (``--target``: its tag spacing has no option); required for one.
    """
    from ..vision.boards import OPTIONS, board_options

    if board.kind == "aprilgrid":
        if target is None:
            raise ValueError("an AprilGrid's handeye command needs its target file")
        options = ["--target", str(target)]
    else:
        options = []
        for name, value in board_options(board).items():
            options += [OPTIONS[name]] if value is True else [OPTIONS[name], f"{value:g}" if isinstance(value, float)
                                                              else str(value)]
    words = ["camtip", "handeye", str(folder), "--board", board.kind, *options]
    words += ["--camera", str(camera)] if camera is not None else []
    words += ["--setup", str(setup)] if setup is not None else []
    return words


def make_board(kind: str, size: str | None = None, square_m: float | None = None, *, marker_m=None, dictionary=None,
               spacing_m=None, asymmetric: bool = False, marker_id=None, target_path=None):
    """The target of ``camtip handeye --board`` (:func:`camtip.vision.boards.make_board`).

    With ``target_path``, the target is read from a Kalibr-style YAML
    (:func:`camtip.io.target_yaml.read_target`) whose ``target_type`` must be ``kind``, and
    no other geometry option may be given. Without it, ``aprilgrid`` is refused (its
    geometry comes from the file). A single marker's pose is less certain than a board's:
    :data:`camtip.vision.boards.MARKER_WARNING` says so in the result's warnings.

    Raises
    ------
    InputError
        Naming the option (or the file, line and key) that is wrong.
    """
    from ..vision.boards import make_board as make

    options = {"--board-size": size, "--square": square_m, "--marker-size": marker_m, "--dictionary": dictionary,
               "--spacing": spacing_m, "--asymmetric": asymmetric or None, "--marker-id": marker_id}
    if target_path is None:
        if kind == "aprilgrid":
            raise InputError("--board aprilgrid needs its target file", expected="--target FILE, Kalibr's "
                             "aprilgrid YAML (target_type, tagCols, tagRows, tagSize, tagSpacing)", found="no --target")
        return make(kind, size, square_m, marker_m=marker_m, dictionary=dictionary, spacing_m=spacing_m,
                    asymmetric=asymmetric, marker_id=marker_id)
    from ..io.target_yaml import read_target

    given = [name for name, value in options.items() if value is not None]
    if given or kind not in ("aprilgrid", "charuco"):
        raise InputError(f"--target with --board {kind}" + (f" and {', '.join(given)}" if given else ""),
                         path=str(target_path), expected="--board aprilgrid or charuco with --target FILE alone "
                         "(the file gives the geometry)", found=", ".join([f"--board {kind}", *given]))
    board = read_target(target_path)
    if board.kind != kind:
        raise InputError("the target file describes another target", path=str(target_path),
                         expected=f"target_type: {kind} (--board {kind})", found=f"target_type: {board.kind}")
    return board
