"""For the applications (``hoi``, the demo), not the libraries: render through EGL on a machine
without a display, unless the user chose a backend. Import this before anything imports mujoco
(MuJoCo reads ``MUJOCO_GL`` when it is first imported)."""

import os

if "MUJOCO_GL" not in os.environ and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
    os.environ["MUJOCO_GL"] = "egl"
