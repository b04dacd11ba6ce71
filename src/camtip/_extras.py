"""The optional dependencies of camtip, imported through one function.

``pip install camtip`` brings numpy and PyYAML only; each other package comes with an
extra (pyproject.toml) and is imported where it is used, through :func:`require`, so that
a command that needs a missing one stops with one line naming the extra to install
(exit status 2 on the command line).
"""

from __future__ import annotations

from importlib import import_module
from types import ModuleType

from .errors import MissingDependencyError

USES = {
    "robot": "a robot model (robot_model in the setup)",
    "report": "drawing the figures of --report",
    "images": "reading or rendering board images",
    "bags": "reading ROS bags (camtip extract)",
    "ur": "a UR arm (camtip collect --robot ur:HOST)",
    "realsense": "a RealSense camera (camtip collect --camera realsense)",
}
"""What each extra is for, in the words of the missing-extra message."""

PACKAGES = {"pinocchio": "pinocchio", "matplotlib": "matplotlib", "cv2": "OpenCV", "rosbags": "rosbags",
            "rtde_control": "ur_rtde", "rtde_receive": "ur_rtde", "pyrealsense2": "pyrealsense2"}
"""The name a user knows each optional module by."""

DEVICE_EXTRAS = ("ur", "realsense")
"""Extras of devices (camtip collect), not in ``all``: they need the device, and their wheels exist for
some platforms only."""


def require(module: str, extra: str, use: str | None = None) -> ModuleType:
    """Import an optional module, or say which extra installs it.

    Parameters
    ----------
    module : str
        The module to import, dotted names allowed (``"matplotlib.figure"``).
    extra : str
        The extra of pyproject.toml that installs it, a key of :data:`USES`.
    use : str, optional
        What needs it, for the message; by default ``USES[extra]``.

    Returns
    -------
    module
        The imported module.

    Raises
    ------
    MissingDependencyError
        When the module cannot be imported: "<use> needs <package>: pip install 'camtip[<extra>]'"
        (with the import's own reason when something else than the module itself is missing).
    """
    try:
        imported = import_module(module)
    except ImportError as exc:
        top = module.partition(".")[0]
        package = PACKAGES.get(top, top)
        missing = (exc.name or "").partition(".")[0]
        reason = "" if missing == top else f" (it cannot be imported: {exc})"
        raise MissingDependencyError(
            f"{use or USES[extra]} needs {package}{reason}: pip install 'camtip[{extra}]'") from exc
    if module == "cv2":
        _silence_opencv(imported)
    return imported


def _silence_opencv(cv2: ModuleType) -> None:
    """No OpenCV log lines (``[ERROR] readHeader`` for every corrupt image): camtip says what went wrong, once."""
    logging = getattr(getattr(cv2, "utils", None), "logging", None)
    if logging is not None and hasattr(logging, "LOG_LEVEL_SILENT"):
        logging.setLogLevel(logging.LOG_LEVEL_SILENT)
