"""The robot-model outputs of ``camtip solve`` and ``camtip handeye``: the URDF and its snippets."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import InputError, NotDeterminedError
from ..io.files import atomic_write_text, keep_copy
from ..kinds import KINDS
from .outputs import check_outputs

if TYPE_CHECKING:
    from ..calibration import CalibrationResult


def robot_outputs(result: CalibrationResult):
    """The joint origins and snippets that put ``result`` into the setup's robot model.

    Returns
    -------
    camtip.robot.outputs.RobotOutputs or camtip.robot.outputs.HandEyeOutputs
        ``camera_origin``/``tooltip_origin`` (new joint origins, parent link -> child link),
        ``urdf_bytes()``, ``camera_yaml()``, ``xacro_args()``, ``tf_command()``; ``camtip handeye``:
        the camera joint from the end effector (eye-in-hand) or from the base or world link
        (eye-to-hand), ``board_snippet()`` (``bMo`` or ``eMo``), no tooltip.

    Raises
    ------
    InputError
        When the setup names no robot model.
    NotDeterminedError
        When the data do not determine the answer (``result.determined`` is False): nothing
        of it may go into the robot model.
    """
    setup = result.setup
    if setup.robot is None:
        raise InputError("the setup has no robot_model, so there is no model to write into", path=setup.path,
                         expected="a robot_model section naming the URDF and its camera and tooltip joints")
    if not result.determined:
        raise NotDeterminedError("the data do not determine the answer, so nothing is written to the robot model: "
                                 + "; ".join(result.undetermined_reasons))
    if result.robot_outputs is None:  # a result not through the pipeline's last stage (camtip.kinds.completed)
        return KINDS[result.kind].robot_outputs(setup.robot, result)
    return result.robot_outputs


def _model_inputs(result: CalibrationResult) -> list[Path]:
    spec = result.setup.robot.spec
    return [p for p in (spec.urdf, spec.srdf, spec.part_urdf, result.setup.path) if p is not None]


def write_robot_model(result: CalibrationResult, out: str | Path | None = None, *, in_place: bool = False) -> Path:
    """Write the setup's URDF with the camera and tooltip joint origins calibrated.

    Only the ``origin`` of those two joints changes (see :mod:`camtip.robot.outputs`); every
    other byte stays. The written file is reloaded with pinocchio and checked to place the
    camera frame and the tooltip where ``result`` says (1e-9) before it replaces anything.

    Parameters
    ----------
    out : path, optional
        Where to write; must not be an input unless ``in_place``.
    in_place : bool
        Write over the input URDF (``out`` omitted or equal to it), keeping a ``.bak`` copy.

    Returns
    -------
    Path
        The file written.
    """
    outputs = robot_outputs(result)
    urdf = outputs.model.spec.urdf
    if in_place:
        target = urdf if out is None else Path(out)
        if target.resolve() != urdf.resolve():
            raise InputError("in place means over the model's URDF", path=str(target),
                             expected=f"no output path, or {urdf}")
    else:
        if out is None:
            raise InputError("no output URDF named", expected="an output path, or in place")
        target = Path(out)
        if target.resolve() == urdf.resolve():
            raise InputError("refusing to overwrite the input URDF", path=str(target),
                             expected="another output path, or --in-place (keeps a .bak)")
        check_outputs({"--write-urdf": target}, _model_inputs(result))
    data = outputs.urdf_bytes()
    from ..robot.outputs import verify_urdf

    verify_urdf(outputs, data)
    if in_place:
        keep_copy(urdf)
    atomic_write_text(target, data.decode("utf-8"))
    return target


def write_robot_snippets(result: CalibrationResult, *, camera_yaml: str | Path | None = None,
                         xacro_args: str | Path | None = None, tf_command: str | Path | None = None,
                         board_snippet: str | Path | None = None) -> list[Path]:
    """Write the camera joint origin YAML, the xacro arguments, the ROS 2 tf command and the board snippet.

    ``camera_yaml``: ``camera: {x, y, z, roll, pitch, yaw}`` (the cell's xacro input);
    ``xacro_args``: ``tip_offset_x:=.. tip_offset_y:=.. tip_offset_z:=..`` relative to the
    model's nominal tooltip (not for eye-to-hand, which calibrates no tooltip); ``tf_command``: one
    ``ros2 run tf2_ros static_transform_publisher`` line (the camera joint's parent to its child);
    ``board_snippet`` (``camtip handeye`` only): the URDF joint of the board, fixed to the base link
    (eye-in-hand) or on the end effector (eye-to-hand). Each is written atomically; returns the paths
    written.

    Raises
    ------
    InputError
        ``xacro_args`` for a hand-eye result, ``board_snippet`` for a ``camtip solve`` result.
    """
    handeye_kind = KINDS[result.kind].hand_eye
    for path, given, option, why in ((xacro_args, handeye_kind, "--write-xacro-args", "hand-eye calibrates no tooltip"),
                                     (board_snippet, not handeye_kind, "--write-board-snippet",
                                      "only camtip handeye estimates a board")):
        if path is not None and given:
            raise InputError(f"{option}: {why}", path=str(path), expected="the outputs of this configuration "
                             "(docs/handeye.md)", found=option)
    outputs = robot_outputs(result)
    texts = {camera_yaml: outputs.camera_yaml, xacro_args: lambda: outputs.xacro_args() + "\n",
             tf_command: lambda: outputs.tf_command() + "\n", board_snippet: lambda: outputs.board_snippet()}
    targets = [Path(p) for p in texts if p is not None]
    check_outputs({str(p): p for p in targets}, _model_inputs(result))
    for path, text in texts.items():
        if path is not None:
            atomic_write_text(path, text())
    return targets
