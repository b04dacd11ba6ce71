"""The setup of the widget commands (``solve``, ``verify``, ``plan``, ``simulate --plan``), with its robot model."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ..io.setup_yaml import read_setup

if TYPE_CHECKING:
    from ..model import Setup


def load_setup(setup_path: str | Path) -> Setup:
    """Read a setup YAML; nominal values missing from it come from its robot model.

    With a ``robot_model`` section (keys in :mod:`camtip.io.robot_model_spec`), pinocchio's forward
    kinematics at the neutral configuration gives ``eMc_nominal`` and ``tooltip_nominal``
    (and an SRDF handle ``hole_in_part``); explicit values in the setup win, with a warning
    in ``setup.warnings``; ``setup.robot`` holds the resolved model.

    Raises
    ------
    SetupError, RobotModelError
    """
    setup = read_setup(setup_path)
    if setup.robot_model is not None:
        from ..robot.model import resolve_setup  # pinocchio is loaded only for a robot model

        resolve_setup(setup)
    return setup
