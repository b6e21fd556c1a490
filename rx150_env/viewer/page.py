"""The page: a ``Recording`` as one self-contained HTML file (no network, no server).

The file holds the vendored three.js (``static/three.module.min.js``, MIT, version in
``static/VENDORED.md``), the viewer's own script and style, and the recording as JSON with its
arrays as base64 little-endian float32. It opens from disk (``file://``), in a notebook cell
(``ViewPage._repr_html_``: an ``<iframe srcdoc>``), or served by anything.

Display decimation only, the figures of ``Recording.summary`` come from the full data:

* the 3D timeline keeps at most ``MAX_FRAMES`` samples (every k-th, the last always kept);
* each plotted series keeps at most ``MAX_PLOT_POINTS`` points: the minimum and maximum of
  each of ``MAX_PLOT_POINTS / 2`` buckets, so a spike is never lost (what a plot's pixel
  column shows anyway).

So the page stays under ``MAX_PAGE_BYTES`` whatever the length of the run (a 10-minute 100 Hz
replay: see docs/viewer.md for the measured size and load time).
"""

from __future__ import annotations

import base64
import html
import json
import math
import re
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from rx150_env.errors import ConfigError
from rx150_env.viewer.recording import Recording
from rx150_env.viewer.scene import scene_json

__all__ = [
    "MAX_FRAMES",
    "MAX_PLOT_POINTS",
    "MAX_PAGE_BYTES",
    "THREE_VERSION",
    "ViewPage",
    "render_page",
    "frame_indices",
    "plot_indices",
]

#: Most samples the 3D timeline holds (12,000: a 10-minute run at 20 Hz; shorter runs whole).
MAX_FRAMES = 12_000
#: Most points a plotted series holds (min and max of MAX_PLOT_POINTS / 2 buckets).
MAX_PLOT_POINTS = 4_000
#: The page's size bound (bytes) for any run of two tracks and twenty plotted series.
MAX_PAGE_BYTES = 4 * 1024 * 1024
#: The vendored three.js release (``static/VENDORED.md``).
THREE_VERSION = "0.170.0"
_EE_SITE = "ee_gripper"


@cache
def _static(name: str) -> str:
    return resources.files("rx150_env.viewer").joinpath("static", name).read_text("utf-8")


def _b64(values: NDArray) -> str:
    """Base64 of the values as little-endian float32 (NaN kept: a gap in a line)."""
    return base64.b64encode(np.ascontiguousarray(values, dtype="<f4").tobytes()).decode("ascii")


def frame_indices(n: int, most: int = MAX_FRAMES) -> NDArray[np.int64]:
    """Which of ``n`` samples the 3D timeline keeps: every k-th (k the smallest stride that
    fits ``most``), and the last."""
    stride = max(1, math.ceil(n / most))
    idx = np.arange(0, n, stride)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return idx


def plot_indices(values: NDArray, most: int = MAX_PLOT_POINTS) -> NDArray[np.int64]:
    """Which samples of one series a plot keeps: all if they fit ``most``; else, per bucket of
    consecutive samples, the one holding the minimum and the one holding the maximum (in time
    order), with the first and last samples."""
    v = np.asarray(values, dtype=np.float64)
    n = v.size
    if n <= most:
        return np.arange(n)
    buckets = max(1, (most - 2) // 2)
    edges = np.linspace(0, n, buckets + 1).astype(np.int64)
    lo = np.where(np.isnan(v), np.inf, v)
    hi = np.where(np.isnan(v), -np.inf, v)
    keep = [0, n - 1]
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        if b > a:
            keep += [a + int(np.argmin(lo[a:b])), a + int(np.argmax(hi[a:b]))]
    return np.unique(np.array(keep, dtype=np.int64))


def _site_path(model: mujoco.MjModel, qpos: NDArray) -> NDArray | None:
    """(F, 3) world positions of the end-effector site at each frame's ``qpos``."""
    try:
        site = model.site(_EE_SITE).id
    except KeyError:
        return None
    data = mujoco.MjData(model)
    out = np.empty((qpos.shape[0], 3))
    for i, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        out[i] = data.site_xpos[site]
    return out


def _mission_json(rec: Recording) -> dict[str, Any] | None:
    m = rec.mission
    if m is None:
        return None
    t = np.linspace(0.0, m.duration, max(2, min(2000, int(m.duration * 50) + 1)))
    planned, _, _ = m.reference(t)
    return {
        "name": m.name,
        "waypoints": _b64(m.waypoints),
        "times": _b64(m.times),
        "planned": _b64(np.asarray(planned)),
    }


def _summary(summary: dict[str, Any]) -> list[list[str]]:
    def fmt(v: Any) -> str:
        if isinstance(v, bool):
            return "yes" if v else "no"
        if isinstance(v, float):
            return "nan" if not math.isfinite(v) else f"{v:.4g}"
        return str(v)

    return [[str(k), fmt(v)] for k, v in summary.items()]


def page_data(rec: Recording) -> dict[str, Any]:
    """What the page's script reads: the scene, the decimated frames and series, the figures."""
    frames = frame_indices(rec.time.size)
    tracks = []
    for i, tr in enumerate(rec.tracks):
        q = tr.qpos[frames]
        entry: dict[str, Any] = {"name": tr.name, "qpos": _b64(q), "rgba": tr.rgba}
        path = _site_path(rec.model, q) if i == 0 or tr.rgba is not None else None
        entry["ee"] = None if path is None else _b64(path)
        tracks.append(entry)
    plots = []
    for p in rec.plots:
        series = []
        for s in p.series:
            idx = plot_indices(s.values)
            series.append(
                {
                    "name": s.name,
                    "t": _b64(rec.time[idx]),
                    "v": _b64(np.asarray(s.values)[idx]),
                    "color": s.color,
                    "dashed": s.dashed,
                }
            )
        plots.append({"title": p.title, "unit": p.unit, "series": series})
    return {
        "title": rec.title,
        "kind": rec.kind,
        "scene": scene_json(rec.model, rec.mocap_pos),
        "samples": int(rec.time.size),
        "time": _b64(rec.time[frames]),
        "tracks": tracks,
        "plots": plots,
        "mission": _mission_json(rec),
        "target": None if rec.target is None else [float(v) for v in rec.target],
        "summary": _summary(rec.summary),
        "three": THREE_VERSION,
    }


def _script_json(data: dict[str, Any]) -> str:
    # Inside <script>, only "</" (and "<!--") can end or confuse the element: escape "<".
    return json.dumps(data, separators=(",", ":"), allow_nan=False).replace("<", "\\u003c")


@cache
def _three_classic() -> str:
    """The vendored ES module as the body of a function returning its exports.

    A classic script runs the same from ``file://``, an ``<iframe srcdoc>`` and a sandbox,
    where importing a module (a blob URL) may be refused; the module's one statement that a
    function body cannot hold is its final ``export{a as B,...}``, which becomes ``return``.
    """
    src = _static("three.module.min.js")
    if "</script" in src.lower() or "<!--" in src:
        raise ConfigError("the vendored three.js holds '</script' or '<!--': it cannot be inlined")
    found = re.search(r"export\s*\{([^}]*)\}\s*;?\s*$", src)
    if found is None or re.search(r"(^|[;}\s])(import|export)[\s{(*]", src[: found.start()]):
        raise ConfigError("the vendored three.js is not one self-contained ES module")
    names = []
    for item in found.group(1).split(","):
        local, _, exported = item.strip().partition(" as ")
        names.append(f"{(exported or local).strip()}:{local.strip()}")
    return src[: found.start()] + "return {" + ",".join(names) + "};"


def render_page(rec: Recording) -> str:
    """The recording as one self-contained HTML page (a string)."""
    parts = {
        "TITLE": html.escape(rec.title),
        "STYLE": _static("viewer.css"),
        "DATA": _script_json(page_data(rec)),
        "THREE_VERSION": THREE_VERSION,
        "THREE": _three_classic(),
        "VIEWER": _static("viewer.js"),
    }
    # One pass: nothing substituted is searched again (three.js itself holds "__THREE__").
    return re.sub(r"@@RX150_([A-Z_]+)@@", lambda m: parts[m.group(1)], _static("page.html"))


class ViewPage:
    """A rendered page: ``html`` (str), ``save(path)``, and shown inline by IPython/Jupyter."""

    def __init__(self, recording: Recording) -> None:
        self.recording = recording
        self.html = render_page(recording)

    def save(self, path: str | Path) -> Path:
        """Write the page to ``path`` (written beside it and renamed, so a reader never sees
        half a page). Returns the path."""
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_name(f".{p.name}.partial")
        tmp.write_text(self.html, encoding="utf-8")
        tmp.replace(p)
        return p

    def _repr_html_(self) -> str:
        doc = html.escape(self.html, quote=True)
        return (
            f'<iframe srcdoc="{doc}" style="width:100%;height:720px;border:0" '
            'sandbox="allow-scripts"></iframe>'
        )

    def __len__(self) -> int:
        return len(self.html.encode("utf-8"))
