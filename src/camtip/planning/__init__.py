"""The planners: the offsets of ``camtip plan``, the robot poses of ``--poses``, the board views of ``--board-views``.

Pure design math (no pinocchio, no file reading): :mod:`.offsets` (D-optimal slider
offsets), :mod:`.poses` (robot orientations at the hole), :mod:`.views` (board views),
sharing :mod:`.candidates` (the candidate set a design chooses from), :mod:`.exchange`
(the exchange optimiser), :mod:`.information` (the information of a set of measurements)
and :mod:`.comparison` (the random comparison). Robot glue, imported only by the plan
commands (inverse kinematics and the cell's checks of :mod:`camtip.robot`):
:mod:`.pose_plan`, :mod:`.board_views` and their shared :mod:`.stops` (the start
configuration, the order of the stops).
"""
