"""Frames to a video file: mp4 through imageio-ffmpeg, or GIF where it is missing.

Shared by ``rx150 baseline`` / ``evaluate --video`` and ``rx150 run-script --video``.
``VideoWriter`` streams: each frame goes to the encoder when it is appended, so a long run
holds one frame in memory, not all of them (a GIF, the fallback, is assembled by its
encoder). ``check_video_path`` refuses a path that cannot be written before any work starts.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from types import TracebackType
from typing import Any

from numpy.typing import NDArray

from rx150_env.errors import ConfigError

__all__ = ["VideoWriter", "check_video_path", "write_video", "VIDEO_SUFFIXES"]

#: Suffixes a video path may have (the encoder picks mp4, or GIF without ffmpeg).
VIDEO_SUFFIXES = ("", ".mp4", ".gif")


def check_video_path(path: str | Path, flag: str = "video") -> Path:
    """A video path that can be written: its folder exists, it is not a folder, and its
    suffix is ``.mp4``, ``.gif`` or none (the writer picks one).

    Raises:
        ConfigError: naming ``flag`` and what is wrong.
    """
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f"{flag} {str(p)!r} is a folder, not a file name")
    if not p.parent.is_dir():
        raise ConfigError(f"{flag} {str(p)!r}: the folder {str(p.parent)!r} does not exist")
    if p.suffix.lower() not in VIDEO_SUFFIXES:
        raise ConfigError(
            f"{flag} {str(p)!r} must end in .mp4 or .gif (or have no suffix); got {p.suffix!r}"
        )
    return p


class VideoWriter:
    """Frames appended one at a time go straight to the encoder (mp4, or GIF without ffmpeg).

    Args:
        path: Where to write; the suffix becomes ``.mp4`` (or ``.gif``). Checked at once
            (``check_video_path``); the file is created with the first frame.
        fps: Frames per second.

    Attributes:
        frames: How many frames were written.
        path: The file written (None until the first frame).
    """

    def __init__(self, path: str | Path, fps: int) -> None:
        self.requested = check_video_path(path)
        self.fps = int(fps)
        self.frames = 0
        self.path: Path | None = None
        self._writer: Any = None

    def _open(self) -> None:
        import imageio.v2 as imageio

        try:
            import imageio_ffmpeg  # noqa: F401

            self.path = self.requested.with_suffix(".mp4")
            self._writer = imageio.get_writer(self.path, fps=self.fps, macro_block_size=1)
        except ImportError:
            self.path = self.requested.with_suffix(".gif")
            self._writer = imageio.get_writer(self.path, duration=1.0 / self.fps, loop=0)

    def append(self, frame: NDArray) -> None:
        """Encode one (H, W, 3) uint8 frame."""
        if self._writer is None:
            self._open()
        self._writer.append_data(frame)
        self.frames += 1

    def close(self) -> Path | None:
        """Finish the file; returns it (None when no frame was appended)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        return self.path

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def write_video(frames: Iterable[NDArray], path: str | Path, fps: int) -> Path:
    """Write frames as mp4 (imageio-ffmpeg) or, failing that, GIF; returns the file written."""
    with VideoWriter(path, fps) as writer:
        for frame in frames:
            writer.append(frame)
    if writer.path is None:
        raise ConfigError(f"no frames to write to {str(path)!r}")
    return writer.path
