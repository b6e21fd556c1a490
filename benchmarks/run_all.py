"""Run every benchmark script in this folder and collect their JSON in results.json.

``python benchmarks/run_all.py`` (or ``make bench``). Each script prints one JSON object; the
figures are side-by-side ratios measured within one run, so they compare across machines
better than the absolute rates do. ``run_all.py bench_ik.py bench_scoring.py`` reruns only
those scripts and keeps the other entries of results.json.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: Each script with its arguments. bench_sysid runs on 20 s logs here (a minute or two, so that
#: ``make bench`` stays a few minutes); its full 60 s run is in results_sysid.json.
SCRIPTS: dict[str, tuple[str, ...]] = {
    "bench_kinematics.py": (),
    "bench_ik.py": (),
    "bench_reset.py": (),
    "bench_scoring.py": (),
    "bench_env.py": (),
    "bench_randomization.py": (),
    "bench_ppo.py": (),
    "bench_vector_env.py": (),
    "bench_interbotix.py": (),
    "bench_sysid.py": ("--duration", "20"),
}


def _last_json(text: str) -> dict | None:
    """The JSON object a script printed, pretty-printed or on one line, after any other output."""
    text = text.strip()
    for start in [i for i, ch in enumerate(text) if ch == "{" and (i == 0 or text[i - 1] == "\n")]:
        try:
            return json.loads(text[start:])
        except json.JSONDecodeError:
            continue
    return None


def main() -> None:
    only = sys.argv[1:]
    unknown = sorted(set(only) - set(SCRIPTS))
    if unknown:
        sys.exit(f"run_all.py: unknown script(s) {unknown}; choose from {list(SCRIPTS)}")
    out = HERE / "results.json"
    results = json.loads(out.read_text()) if only and out.is_file() else {}
    results["date"] = time.strftime("%Y-%m-%d %H:%M:%S")
    for name in only or SCRIPTS:
        print(f"running {name} ...", file=sys.stderr)
        proc = subprocess.run(
            [sys.executable, str(HERE / name), *SCRIPTS[name]],
            capture_output=True,
            text=True,
            check=False,
        )
        results[name] = _last_json(proc.stdout) if proc.returncode == 0 else None
        if results[name] is None:
            results[name] = {"error": proc.stderr[-2000:]}
    out.write_text(json.dumps(results, indent=2))
    print(json.dumps(results, indent=2))
    print(f"wrote {out}", file=sys.stderr)


if __name__ == "__main__":
    main()
