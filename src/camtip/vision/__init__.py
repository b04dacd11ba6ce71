"""Calibration boards in images: layouts, detection, board poses, synthetic images.

Pure computation on numpy images (no file is read here). OpenCV
(``opencv-python-headless``) is imported inside the functions that need it, so that
importing :mod:`camtip` stays fast and works without it.

- :mod:`camtip.vision.boards`: :class:`BoardSpec`, the board layout and its corners in the
  board frame ``o``.
- :mod:`camtip.vision.detect`: :func:`detect_board`, sub-pixel corners in an image.
- :mod:`camtip.vision.pnp`: :func:`board_pose`, ``cMo`` with its covariance from the
  corner noise; :func:`project_points`.
- :mod:`camtip.vision.render`: :func:`render_board`, a synthetic image of a board at a
  known pose (tests and benches).
"""
