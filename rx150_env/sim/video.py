"""Frames to a video file: mp4 through imageio-ffmpeg, or GIF where it is missing.

Shared by ``rx150 baseline`` / ``evaluate --video`` and ``rx150 run-script --video``.
"""

from __future__ import annotations

from pathlib import Path

from numpy.typing import NDArray

__all__ = ["write_video"]


def write_video(frames: list[NDArray], path: str | Path, fps: int) -> Path:
    """Write frames as mp4 (imageio-ffmpeg) or, failing that, GIF; returns the file written."""
    import imageio.v2 as imageio

    path = Path(path)
    try:
        import imageio_ffmpeg  # noqa: F401

        imageio.mimwrite(path.with_suffix(".mp4"), frames, fps=fps, macro_block_size=1)
        return path.with_suffix(".mp4")
    except ImportError:
        gif = path.with_suffix(".gif")
        imageio.mimwrite(gif, frames, duration=1.0 / fps, loop=0)
        return gif
