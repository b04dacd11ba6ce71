"""One module per command of the ``camtip`` command line, each returning a result object.

``solve``, ``verify``, ``handeye``, ``intrinsics``, ``simulate``, ``plan`` (widget offsets),
``plan_poses`` (``plan --poses``), ``plan_board_views`` (``plan --board-views``), ``extract``
and ``collect``; shared by several: ``setup`` (the setup with its robot model),
``robot_model`` (the URDF and its snippets), ``report`` (the result JSON, summary and report
folder), ``outputs`` (the output-path checks) and ``boards`` (the board options).
:mod:`camtip.api` re-exports their public names lazily; a command module imports only what
its command runs.
"""
