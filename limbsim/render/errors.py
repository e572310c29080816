"""The renderers' errors: no OpenGL backend (:class:`RenderError`), or a frame drawn without the
limb (:class:`BlankRenderError`); the command line exits 3 on either (:mod:`limbsim.exit_codes`).
"""

__all__ = ["BlankRenderError", "RenderError"]


class RenderError(RuntimeError):
    """No OpenGL backend can render here; the message says what was tried and what to install."""


class BlankRenderError(RenderError):
    """MuJoCo drew a frame without the limb where the camera puts it (see
    :mod:`limbsim.render.check`); no image is written. The command line exits 3."""
