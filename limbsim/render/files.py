"""Image and video files: PNG or JPEG by the extension, MP4 through ffmpeg, each written atomically.

A file appears complete or not at all (written under a temporary name, then renamed); its folder
must exist (a typing mistake in a folder name would otherwise scatter files silently); the same
image gives the same bytes.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np

from limbsim.render.errors import RenderError

__all__ = ["IMAGE_FORMATS", "check_image_path", "save_image", "save_png"]

IMAGE_FORMATS = {".png": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG"}
"""Image file extensions :func:`save_image` writes, and the format each names."""
JPEG_QUALITY = 95


@contextlib.contextmanager
def _atomic_output(path: Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; moved onto ``path`` once complete.

    The writer writes the temporary file; when it returns, the file is flushed to disk and
    ``os.replace``-d onto ``path`` in one step. If it fails or the process dies part way,
    ``path`` keeps what it held before (nothing, or the previous complete file), and the
    temporary name (``.<stem>.<pid>.partial<suffix>``, hidden) does not look finished. The
    suffix is kept because ffmpeg chooses the container from it. Creates the folder.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.partial{path.suffix}")
    try:
        yield tmp
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        try:
            os.replace(tmp, path)
        except OSError as e:  # name the file asked for, not the temporary one
            raise OSError(e.errno, e.strerror, str(path)) from None
    finally:
        tmp.unlink(missing_ok=True)


def _check_output_path(path: str | os.PathLike[str], *, suffixes: Sequence[str] | None = None,
                      what: str = "file", example: str = "elbow90.png") -> Path:
    """``path`` as a Path once it can be written: a file name in an existing folder.

    The folder is not created (as ``limbsim batch`` does not create it): a typing mistake in
    a folder name would otherwise scatter files silently.

    Args:
        path: the file to write.
        suffixes: the allowed extensions (lower case, with the dot), or None for any.
        what: what the file is, for the messages.
        example: a file name to suggest.

    Raises:
        ValueError: an empty name, an existing folder, an extension not in ``suffixes`` or a
            folder that does not exist (the message names it).
    """
    text = os.fspath(path)
    if not str(text).strip():
        raise ValueError(f"The {what} name is empty; give a file name such as {example}.")
    p = Path(text)
    if p.is_dir():
        raise ValueError(f"cannot write {text!r}: it is a folder; give the {what}'s name "
                         f"inside it, e.g. "
                         f"{str(p / example)!r}.")
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise ValueError(f"{text!r} has the extension {p.suffix!r}; the {what} must end in "
                         f"{', '.join(suffixes[:-1])} or {suffixes[-1]} (the format follows "
                         f"the extension).")
    if not p.parent.is_dir():
        raise ValueError(f"The folder of {text!r} does not exist; create {str(p.parent)!r} "
                         f"first.")
    return p


def check_image_path(path: str | os.PathLike[str]) -> Path:
    """``path`` as a Path once :func:`save_image` can write it: a ``.png``, ``.jpg`` or
    ``.jpeg`` file name in an existing folder (check it before rendering).

    Raises:
        ValueError: an empty name, a folder, another extension or a missing folder.
    """
    return _check_output_path(path, suffixes=tuple(IMAGE_FORMATS), what="image file")


def save_image(image: np.ndarray, path: str | Path) -> Path:
    """Write an (H, W, 3) uint8 image in the format its extension names (:data:`IMAGE_FORMATS`:
    ``.png``, or ``.jpg``/``.jpeg`` at quality 95), with Pillow through mediapy.

    The file appears complete or not at all (written under a temporary name, then renamed);
    its folder must exist. The same image gives the same bytes.

    Raises:
        ValueError: a bad image, an unknown extension, a missing folder or an empty name.
    """
    import mediapy

    a = np.asarray(image)
    if a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8:
        raise ValueError(f"An image to save needs shape (H, W, 3) and dtype uint8; got shape "
                         f"{a.shape} and dtype {a.dtype}.")
    path = check_image_path(path)
    fmt = IMAGE_FORMATS[path.suffix.lower()]
    options = {"quality": JPEG_QUALITY} if fmt == "JPEG" else {}
    with _atomic_output(path) as tmp:
        mediapy.write_image(tmp, a, fmt=fmt, **options)
    return path


def save_png(image: np.ndarray, path: str | Path) -> Path:
    """Write an (H, W, 3) uint8 image as PNG to a ``.png`` path (see :func:`save_image`).

    Raises:
        ValueError: ``path`` does not end in ``.png`` (:func:`save_image` writes JPEG), or as
            :func:`save_image`.
    """
    if Path(path).suffix.lower() != ".png":
        raise ValueError(f"save_png writes PNG, and {str(path)!r} does not end in .png; use "
                         f"save_image for {', '.join(IMAGE_FORMATS)}.")
    return save_image(image, path)


def _ensure_ffmpeg() -> None:
    """Point mediapy at an ffmpeg: the one on PATH, else imageio-ffmpeg's bundled binary."""
    import mediapy

    if shutil.which("ffmpeg"):
        return
    try:
        import imageio_ffmpeg
    except ImportError:
        raise RenderError("Writing MP4 needs ffmpeg, and none is on PATH; `apt-get install -y "
                          "ffmpeg` or `pip install imageio-ffmpeg`.") from None
    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
