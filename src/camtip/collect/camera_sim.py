"""``--camera sim``: the board rendered from the simulated arm's true camera.

Each image is what the rehearsal (``camtip simulate --plan``) renders: the board at
``cMo_true = inverse(bMe_true @ eMc_true) @ bMo_true`` through the plan's intrinsics, blurred by
:data:`camtip.api.RENDER_BLUR_PX`, with the image noise that gives corners of about the plan's
``corner_noise_px``. The noise of the ``j``-th frame at a stop is drawn from a generator seeded by
``(seed, CAMERA_STREAM, stop, j)``: a resumed run renders the same images.

The test option ``occlude`` (``--sim-occlude 3,5``) hides the right half of the board (a
background-grey rectangle over the right half of its corners' pixel box) at those stops: the
detector must then miss it and the stop is skipped.
"""

from __future__ import annotations

import numpy as np

from .. import se3

CAMERA_STREAM = 2
"""The second word of the seed of the camera's per-frame draws (the robot's is 1)."""


class SimCamera:
    """The simulated camera of a :class:`~camtip.collect.robot_sim.SimRobot`.

    Parameters
    ----------
    robot : SimRobot
        Gives the true end effector and the stop number at each grab.
    eMc_true, bMo_true : ndarray, shape (4, 4)
        The true optical frame in the end effector, the true board in the base, m.
    board : camtip.vision.boards.BoardSpec
    intrinsics : camtip.io.camera_model.CameraIntrinsics
    corner_noise_px : float
        The plan's corner noise: sets the image noise (as the rehearsal does).
    seed : int
    occlude : iterable of int
        Stop numbers at which half of the board is hidden.
    """

    def __init__(self, robot, eMc_true: np.ndarray, bMo_true: np.ndarray, board, intrinsics,
                 corner_noise_px: float, seed: int, occlude=()) -> None:
        from ..commands.simulate import RENDER_BLUR_PX, RENDER_GREY_PER_PX, RENDER_MAX_GREY

        self.robot, self.eMc_true, self.bMo_true = robot, eMc_true, bMo_true
        self.board, self.intrinsics, self.seed = board, intrinsics, int(seed)
        self.blur_px = RENDER_BLUR_PX
        self.grey = min(RENDER_GREY_PER_PX * corner_noise_px, RENDER_MAX_GREY)
        self.occlude = frozenset(int(n) for n in occlude)
        self._frames: dict = {}

    def board_in_camera(self) -> np.ndarray:
        """``cMo_true`` (4, 4) now, m."""
        return se3.inverse(self.robot.true_end_effector() @ self.eMc_true) @ self.bMo_true

    def _occlusion(self, cMo: np.ndarray):
        from ..vision.pnp import project_points

        pixels = project_points(cMo, self.board.object_points(), self.intrinsics)
        low, high = pixels.min(axis=0), pixels.max(axis=0)
        return (float((low[0] + high[0]) / 2), float(low[1] - 5), float(high[0] + 5), float(high[1] + 5))

    def grab(self) -> np.ndarray:
        from .._extras import require
        from ..vision.render import render_board

        require("cv2", "images")
        stop = self.robot.stop_number
        frame = self._frames.get(stop, 0)
        self._frames[stop] = frame + 1
        rng = np.random.default_rng([self.seed, CAMERA_STREAM, -1 if stop is None else int(stop), frame])
        cMo = self.board_in_camera()
        occlusion = self._occlusion(cMo) if stop in self.occlude else None
        return render_board(self.board, cMo, self.intrinsics, blur_sigma_px=self.blur_px, noise_std=self.grey,
                            rng=rng, occlusion=occlusion)

    def close(self) -> None:
        pass
