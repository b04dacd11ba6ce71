"""``camtip collect``: run a board-view plan on a robot and record the hand-eye folder.

- :mod:`.backends`: the two small protocols :class:`~.backends.Robot` and :class:`~.backends.Camera`,
  the errors of a backend, and ``--robot`` / ``--camera`` read into a backend;
- the backends, one class each: :mod:`.robot_sim`, :mod:`.robot_ur` (``ur-rtde``), :mod:`.camera_sim`,
  :mod:`.camera_opencv` (``cv2.VideoCapture``), :mod:`.camera_realsense` (``pyrealsense2``),
  :mod:`.camera_folder` (the newest image an external grabber wrote);
- :mod:`.checks`: the live checks at each stop (the board, the image still, the configuration reached);
- :mod:`.stop_files`: a stop's files written as one complete set, or not at all;
- :mod:`.session`: the plan re-checked against the cell, then the loop over the stops, resume and
  the summary (``collect.json``);
- :mod:`.command`: the command's call, :func:`~.command.collect` (re-exported by :mod:`camtip.api`).

Only the UR and RealSense adapters import their optional packages, inside their constructors.
"""
