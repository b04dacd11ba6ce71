"""The cell a plan runs in, and the checks of every stop and waypoint.

The setup's ``cell`` section (:class:`camtip.model.Cell`) gives the camera's intrinsics,
the part points the localisation must see, the cell's own joint limits and the obstacle
boxes. A configuration ``q`` (nv,) of the :class:`~camtip.robot.inverse_kinematics.Chain`
passes when:

1. every joint is within the limits (the URDF's, replaced by ``cell.joint_limits``);
2. (stops only) every part point is inside the image with ``image_margin_px`` and within
   ``depth_range_m`` along the optical axis (:func:`camtip.vision.visibility.view_of`,
   through the setup's ``camera_nominal`` and the fixed transform from the camera frame to
   ``cell.optical_frame``); skipped without ``camera_intrinsics``;
3. the robot is on the approach side of the part's plane (the plane through the hole normal
   to the approach, within ``part_radius_m`` of the hole) and outside the obstacle boxes, by
   ``min_clearance_m`` at least. Without collision geometry the robot is its *skeleton*: the
   segments between the origins of the joints that move the end effector, the end effector
   and the tooltip (the tooltip segment is not checked against the part's plane: it enters
   the hole), sampled every :data:`SKELETON_STEP_M`;
4. when the URDF has collision geometry (pinocchio's ``buildGeomFromUrdf``; meshes found
   through ``cell.package_dirs``): the obstacles are added to it as ``coal.Box`` objects,
   and ``computeDistances`` gives the distance of every pair of geometries that are not on
   the same or adjacent joints and not both fixed in the cell, which must be at least
   ``min_clearance_m`` (a collision is a negative or zero distance).

Frames: ``b`` the robot base (URDF root), ``e`` the end effector, ``c`` the setup's camera
frame, ``k`` the optical frame, ``o`` the part. Metres and radians.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .. import se3
from .._extras import require
from ..errors import SetupError
from ..model import Setup
from .inverse_kinematics import Chain

SKELETON_STEP_M = 0.02
"""Spacing of the points checked along the skeleton's segments, m."""

__all__ = ["CellModel", "StopCheck", "load_cell", "with_joint_limits"]


@dataclass
class StopCheck:
    """The outcome of :meth:`CellModel.check` for one configuration.

    Attributes
    ----------
    passed : bool
    reason : str or None
        The first check that failed (None when every one passed).
    pixel_box : tuple of 4 floats or None
        ``(u_min, v_min, u_max, v_max)`` of the seen points, pixels (None: not checked).
    depth_m : tuple of 2 floats or None
        Nearest and farthest depth of the seen points along the optical axis, m.
    clearance_m : float
        Smallest distance to the part's plane, an obstacle or (with collision geometry)
        between links, m (``inf`` when nothing was near enough to be checked).
    nearest : str
        What that distance is to.
    largest_move_rad : float or None
        Largest joint move from the previous configuration (rad, m for a prismatic joint).
    largest_move_joint : str or None
    """

    passed: bool
    reason: str | None
    pixel_box: tuple | None
    depth_m: tuple | None
    clearance_m: float
    nearest: str
    largest_move_rad: float | None = None
    largest_move_joint: str | None = None


def with_joint_limits(chain: Chain, setup: Setup) -> Chain:
    """The chain with ``cell.joint_limits`` replacing the URDF's.

    Raises
    ------
    SetupError
        When a limit names no joint of the chain (the closest name suggested).
    """
    limits = setup.cell.joint_limits
    if not limits:
        return chain
    lower, upper = chain.lower.copy(), chain.upper.copy()
    for name, (low, high) in limits.items():
        if name not in chain.joint_names:
            import difflib  # here: only a misspelt joint needs it

            close = difflib.get_close_matches(name, chain.joint_names, n=1)
            raise SetupError(f"cell.joint_limits names no joint of the robot model: {name!r}"
                             + (f" (did you mean {close[0]!r}?)" if close else ""), path=setup.path,
                             line=setup.cell.line, expected="one of " + ", ".join(chain.joint_names), found=name)
        j = chain.joint_names.index(name)
        lower[j], upper[j] = low, high
    return replace(chain, lower=lower, upper=upper)


def _box_distance(points: np.ndarray, bMx: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Signed distance (M,) of points (M, 3) in the base to a box (negative inside), m."""
    local = se3.transform_points(se3.inverse(bMx), points)
    q = np.abs(local) - 0.5 * size
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    return outside + np.minimum(q.max(axis=1), 0.0)


def _sampled(points: np.ndarray) -> np.ndarray:
    """Points every :data:`SKELETON_STEP_M` or closer along the polyline through ``points`` (K, 3)."""
    samples = [points[:1]]
    for a, b in zip(points, points[1:]):
        count = max(1, int(np.ceil(np.linalg.norm(b - a) / SKELETON_STEP_M)))
        samples.append(a + np.linspace(0.0, 1.0, count + 1)[1:, None] * (b - a))
    return np.vstack(samples)


class CellModel:
    """The robot, the camera and the cell of a setup, for :meth:`check`.

    Build it with :func:`load_cell`. ``warnings`` holds what the checks cannot cover (no
    collision geometry).
    """

    def __init__(self, setup: Setup, chain: Chain, urdf_path: str | Path, bMo: np.ndarray) -> None:
        self.setup, self.cell, self.chain = setup, setup.cell, chain
        self.bMo = np.asarray(bMo, dtype=float)
        self.hole_in_base = se3.transform_points(self.bMo, np.asarray(setup.hole_in_part, dtype=float))
        self.warnings: list[str] = []
        approach = getattr(setup.plan_poses, "approach_in_part", None)
        self.approach_in_base = None if approach is None else self.bMo[:3, :3] @ approach
        self.part_points = (np.asarray(setup.hole_in_part, dtype=float)[None] if self.cell.part_points is None
                            else self.cell.part_points)
        self.eMk = setup.eMc_nominal @ self._camera_to_optical()
        model = chain.model
        self._skeleton_joints = [i for i in model.supports[model.frames[chain.frame_id].parentJoint] if i > 0]
        self.geometry, self.geometry_data, self._pair_names = self._collision_geometry(urdf_path)
        if self.geometry is None:
            self.warnings.append("the URDF has no collision geometry: only the part's plane and the obstacle boxes "
                                 "were checked, along the segments between the joint origins, the end effector "
                                 "and the tooltip (no self-collision check)")

    # ------------------------------------------------------------------ set-up
    def _camera_to_optical(self) -> np.ndarray:
        """``cMk`` (4, 4): the optical frame in the setup's camera frame, from the URDF at rest."""
        name = self.cell.optical_frame
        if name is None:
            return np.eye(4)
        model = self.chain.model
        robot = getattr(self.setup, "robot", None)
        camera = robot.spec.camera_frame if robot is not None else (self.setup.robot_model or {}).get("camera_frame")
        for frame in (name, camera):
            if not isinstance(frame, str) or not model.existFrame(frame):
                raise SetupError(f"cell.optical_frame: no frame {frame!r} in the robot model", path=self.setup.path,
                                 line=self.cell.line, expected="a frame of the URDF (the image's optical frame)",
                                 found=str(frame))
        pin = require("pinocchio", "robot")

        data = model.createData()
        pin.framesForwardKinematics(model, data, pin.neutral(model))
        bMc = data.oMf[model.getFrameId(camera)].homogeneous
        bMk = data.oMf[model.getFrameId(name)].homogeneous
        return se3.inverse(bMc) @ bMk

    def _collision_geometry(self, urdf_path):
        """pinocchio's collision model with the obstacle boxes, its data and pair names; Nones without geometry."""
        pin = require("pinocchio", "robot")
        coal = require("coal", "robot")

        model = self.chain.model
        try:
            geometry = pin.buildGeomFromUrdf(model, str(urdf_path), pin.GeometryType.COLLISION,
                                             package_dirs=list(self.cell.package_dirs))
        except (RuntimeError, ValueError) as exc:
            self.warnings.append(f"the collision geometry of {urdf_path} did not load "
                                 f"({str(exc).splitlines()[0][:120]})")
            return None, None, []
        if geometry.ngeoms == 0:
            return None, None, []
        robot_count = geometry.ngeoms
        for obstacle in self.cell.obstacles:
            box = pin.GeometryObject(f"obstacle {obstacle.name}", 0, 0, pin.SE3(obstacle.bMx),
                                     coal.Box(*obstacle.size_m))
            geometry.addGeometryObject(box)
        names = []
        for a in range(geometry.ngeoms):
            for b in range(a + 1, geometry.ngeoms):
                ja, jb = geometry.geometryObjects[a].parentJoint, geometry.geometryObjects[b].parentJoint
                if ja == jb or model.parents[ja] == jb or model.parents[jb] == ja or (b >= robot_count and ja == 0):
                    continue
                geometry.addCollisionPair(pin.CollisionPair(a, b))
                names.append(f"{geometry.geometryObjects[a].name} and {geometry.geometryObjects[b].name}")
        return geometry, pin.GeometryData(geometry), names

    # ------------------------------------------------------------------ checks
    def skeleton(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The robot's skeleton at ``q``: sampled points (P, 3) of the arm, then of the tool segment (T, 3).

        Call after :meth:`Chain.forward` at ``q`` (it reads ``chain.data``).
        """
        data = self.chain.data
        joints = [data.oMi[i].translation for i in self._skeleton_joints]
        bMe = data.oMf[self.chain.frame_id].homogeneous
        arm = _sampled(np.array(joints + [bMe[:3, 3]]))
        tip = se3.transform_points(bMe, np.asarray(self.setup.tooltip_nominal, dtype=float))
        return arm, _sampled(np.array([bMe[:3, 3], tip]))

    def _limits(self, q: np.ndarray) -> str | None:
        chain = self.chain
        outside = [f"{n} = {v:.4g} outside [{lo:.4g}, {hi:.4g}]"
                   for n, v, lo, hi in zip(chain.joint_names, q, chain.lower, chain.upper) if not lo <= v <= hi]
        return "joint limits: " + "; ".join(outside) if outside else None

    def _clearances(self, q: np.ndarray) -> list[tuple[float, str]]:
        """(distance, what) of the part's plane, each obstacle and the nearest collision pair."""
        arm, tool = self.skeleton(q)
        found = []
        if self.approach_in_base is not None:
            near = arm[np.linalg.norm(arm - self.hole_in_base, axis=1) <= self.cell.part_radius_m]
            if len(near):
                found.append((float(np.min(-(near - self.hole_in_base) @ self.approach_in_base)),
                              "the part's plane"))
        everything = np.vstack([arm, tool])
        for obstacle in self.cell.obstacles:
            found.append((float(_box_distance(everything, obstacle.bMx, obstacle.size_m).min()),
                          f"obstacle {obstacle.name}"))
        if self.geometry is not None and self._pair_names:
            pin = require("pinocchio", "robot")

            pin.updateGeometryPlacements(self.chain.model, self.chain.data, self.geometry, self.geometry_data)
            pin.computeDistances(self.geometry, self.geometry_data)
            distances = [r.min_distance for r in self.geometry_data.distanceResults]
            k = int(np.argmin(distances))
            found.append((float(distances[k]), self._pair_names[k]))
        return found

    def check(self, q: np.ndarray, previous: np.ndarray | None = None, *, view: bool = True,
              bMp: np.ndarray | None = None, points_p: np.ndarray | None = None) -> StopCheck:
        """Check one configuration.

        Parameters
        ----------
        q : ndarray, shape (nv,)
            Joint values, the chain's order (rad, m).
        previous : ndarray, shape (nv,), optional
            The configuration before: the largest joint move is reported.
        view : bool
            Check that the camera sees the points (a stop); False for a waypoint of the motion.
        bMp, points_p : ndarray, shapes (4, 4) and (M, 3), optional
            The points to see (frame ``p`` in the base, m); by default the part points at ``bMo``.

        Returns
        -------
        StopCheck
        """
        q = np.asarray(q, dtype=float)
        move = joint = None
        if previous is not None:
            steps = np.abs(q - np.asarray(previous, dtype=float))
            j = int(np.argmax(steps))
            move, joint = float(steps[j]), self.chain.joint_names[j]
        reason = self._limits(q)
        bMe = self.chain.forward(q)
        box = depth = None
        if view and self.cell.intrinsics is not None:
            seen = self.view(bMe, self.bMo if bMp is None else bMp, self.part_points if points_p is None else points_p)
            box, depth = seen.pixel_box, seen.depth_range
            if reason is None and not seen.sees_all:
                reason = f"camera view: {seen.reason}"
        clearances = self._clearances(q)
        clearance, nearest = min(clearances, default=(float("inf"), "nothing near"))
        if reason is None and clearance < self.cell.min_clearance_m:
            reason = (f"clearance {1e3 * clearance:.1f} mm to {nearest} (at least {1e3 * self.cell.min_clearance_m:g} "
                      "mm wanted)" if clearance > 0 else f"collision with {nearest}")
        return StopCheck(reason is None, reason, box, depth, clearance, nearest, move, joint)

    def view(self, bMe: np.ndarray, bMp: np.ndarray, points_p: np.ndarray):
        """:func:`camtip.vision.visibility.view_of` of points (M, 3) of frame ``p`` at ``bMp`` from the end effector at ``bMe``."""
        from ..vision.visibility import view_of

        kMp = se3.inverse(bMe @ self.eMk) @ bMp
        return view_of(kMp, points_p, self.cell.intrinsics, margin_px=self.cell.image_margin_px,
                       depth_range_m=self.cell.depth_range_m)

    def hole_inside(self) -> str | None:
        """What fixed part of the cell the hole lies in (an obstacle, a geometry fixed to the base), or None."""
        return self.point_inside(self.hole_in_base)

    def point_inside(self, point_b: np.ndarray) -> str | None:
        """What fixed part of the cell the point (3,), robot base, m, lies in (an obstacle, a geometry fixed to the
        base), or None."""
        point_b = np.asarray(point_b, dtype=float)
        for obstacle in self.cell.obstacles:
            if _box_distance(point_b[None], obstacle.bMx, obstacle.size_m)[0] <= 0:
                return f"obstacle {obstacle.name}"
        if self.geometry is None:
            return None
        pin = require("pinocchio", "robot")
        coal = require("coal", "robot")

        probe = coal.CollisionObject(coal.Sphere(1e-4), np.eye(3), point_b)
        fixed = [i for i, o in enumerate(self.geometry.geometryObjects)
                 if o.parentJoint == 0 or (self._skeleton_joints and o.parentJoint == self._skeleton_joints[0])]
        pin.framesForwardKinematics(self.chain.model, self.chain.data, self.chain.neutral)
        pin.updateGeometryPlacements(self.chain.model, self.chain.data, self.geometry, self.geometry_data)
        for i in fixed:
            obj = self.geometry.geometryObjects[i]
            placement = self.geometry_data.oMg[i]
            other = coal.CollisionObject(obj.geometry, placement.rotation, placement.translation)
            result = coal.CollisionResult()
            if coal.collide(probe, other, coal.CollisionRequest(), result):
                return f"the robot's {obj.name}"
        return None


def load_cell(setup: Setup, chain: Chain, urdf_path: str | Path, bMo: np.ndarray) -> CellModel:
    """The :class:`CellModel` of a setup: ``chain`` (with :func:`with_joint_limits` applied), the URDF it
    came from (for its collision geometry) and the part's pose ``bMo`` (4, 4) in the base."""
    return CellModel(setup, chain, urdf_path, bMo)
