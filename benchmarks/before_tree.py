"""The implementation a speed change replaced, importable next to the current one.

``before("rx150_env/ik.py")`` returns the module as it was at ``BEFORE_REV`` (read with
``git show``, so the benchmark times old and new code in the same process, side by side), or
None when git or the revision is not available (a source archive): the benchmarks then report
the current code alone. The old module's imports of modules that have moved since (the
one-house layout) are pointed at their new homes (``MOVED``).
"""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from types import ModuleType

#: The commit before "Speed where users wait" (IK failure paths, lag search).
BEFORE_REV = "36d030e"
REPO = Path(__file__).resolve().parent.parent
#: Modules the old sources import, and where they live now.
MOVED = {
    "rx150_env.kinematics": "rx150_env.arm.kinematics",
    "rx150_env.ik": "rx150_env.arm.ik",
    "rx150_env.trajectory": "rx150_env.arm.trajectory",
    "rx150_env.mission": "rx150_env.missions.mission",
    "rx150_env.scoring": "rx150_env.missions.scoring",
}


def before(path: str) -> ModuleType | None:
    """The module at ``path`` (repository-relative) as of ``BEFORE_REV``, or None."""
    try:
        source = subprocess.run(
            ["git", "show", f"{BEFORE_REV}:{path}"],
            cwd=REPO,
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    for old, new in MOVED.items():
        source = re.sub(rf"\b{re.escape(old)}\b", new, source)
    name = "before_" + Path(path).stem
    with tempfile.NamedTemporaryFile("w", suffix=".py", delete=False) as f:
        f.write(source)
    spec = importlib.util.spec_from_file_location(name, f.name)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up here
    spec.loader.exec_module(module)
    Path(f.name).unlink()
    return module
