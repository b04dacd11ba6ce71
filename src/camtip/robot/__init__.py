"""Robot-model glue: read the nominal camera and tooltip from a URDF (and the hole from an
SRDF handle), write the calibrated values back into the URDF.

Only this package imports pinocchio, and only inside the functions that need it, so that
``camtip solve`` without a ``robot_model`` section never loads it.

Modules: :mod:`.spec` (the setup's ``robot_model`` keys), :mod:`.urdf_text` (a URDF's tree
read with line numbers and byte spans, and the byte-preserving edit of joint origins),
:mod:`.model` (pinocchio forward kinematics, checks, nominal values), :mod:`.srdf` (HPP
handles), :mod:`.outputs` (the calibrated joint origins and the snippets for ROS/xacro).
"""
