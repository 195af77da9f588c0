"""The robot service: the MuJoCo Baxter, its scenes, motion primitives and controller execution.

Rendering is headless. The GL back end must be chosen before MuJoCo is first imported, so it is
chosen here, when anything of this package is imported: ``MUJOCO_GL`` defaults to ``egl``
(``osmesa`` is the fallback, set it explicitly where EGL is missing).
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
