"""The browser viewer: any run of the arm as one self-contained HTML page.

An env episode, a joint log, a replay of a log beside its twin, a dataset episode: each becomes
a ``Recording`` (``recording``, ``sources``), drawn from the compiled MuJoCo model's own geoms
(``scene``) into a page with a timeline, synchronised plots and the mission (``page``). The
page needs no display, no server and no network: ``rx150 view PATH`` writes and opens it;
``view(...)`` returns a ``ViewPage`` that a notebook shows inline.

May import: errors, yaml_io, arm, missions, logs, sim, twin, envs, policies, registration, rl
(the episode and dataset sources); nothing imports it but the CLI.
"""

from rx150_env.viewer.page import MAX_FRAMES, MAX_PAGE_BYTES, MAX_PLOT_POINTS, ViewPage
from rx150_env.viewer.recording import Plot, Recording, Series, Track
from rx150_env.viewer.sources import open_recording, view

__all__ = [
    "view",
    "open_recording",
    "ViewPage",
    "Recording",
    "Track",
    "Plot",
    "Series",
    "MAX_FRAMES",
    "MAX_PLOT_POINTS",
    "MAX_PAGE_BYTES",
]
