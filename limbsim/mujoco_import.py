"""MuJoCo imported once, safely: a ``MUJOCO_GL`` value MuJoCo refuses does not stop limbsim.

Every limbsim module that needs MuJoCo at import time imports it from here first
(``from limbsim.mujoco_import import mujoco``), so that the first import of MuJoCo in a process is
this one.
"""

from __future__ import annotations

import os

__all__ = ["REJECTED_MUJOCO_GL", "import_mujoco", "mujoco"]

REJECTED_MUJOCO_GL: str | None = None
"""The value of ``MUJOCO_GL`` that MuJoCo refused at import, if any (see :func:`import_mujoco`);
the renderers report it when asked for a renderer."""


def import_mujoco():
    """Import MuJoCo even when ``MUJOCO_GL`` holds a value it does not know.

    MuJoCo reads ``MUJOCO_GL`` when it is first imported and raises ``RuntimeError`` on an
    unknown value (``MUJOCO_GL=osmes``), which would make every limbsim command fail with a
    traceback although only rendering uses OpenGL. The value is set aside (removed from the
    environment and kept in :data:`REJECTED_MUJOCO_GL`) and the import retried; the renderer
    then refuses to start and names the value, so nothing renders with a backend the user did
    not ask for.
    """
    global REJECTED_MUJOCO_GL
    try:
        import mujoco
    except RuntimeError as e:
        value = os.environ.get("MUJOCO_GL")
        if value is None or "MUJOCO_GL" not in str(e):
            raise
        del os.environ["MUJOCO_GL"]
        REJECTED_MUJOCO_GL = value
        import mujoco
    return mujoco


mujoco = import_mujoco()
