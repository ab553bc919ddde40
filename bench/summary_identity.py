#!/usr/bin/env python3
"""Is every experiment's ``summary.json`` at its default config the same as before a change?

Two modes::

    python bench/summary_identity.py run DIR [NAME ...]   # testbed run NAME --out DIR/NAME --quiet
    python bench/summary_identity.py compare DIR_A DIR_B  # the summaries that differ, and where

``run`` runs every experiment of ``testbed list`` (or the NAMEs given) at its default config with
the interpreter running this script, from the current directory (so that a checkout of another
commit runs its own code: ``cd /tmp/pristine && python /path/to/bench/summary_identity.py run
/tmp/identity_before``), and writes ``DIR/timings.json``: the wall time of each run and its exit
code. An experiment whose folder ``DIR/NAME/summary.json`` already exists is skipped, so an
interrupted capture resumes.

``compare`` loads ``DIR_A/NAME/summary.json`` and ``DIR_B/NAME/summary.json`` for every NAME in
both, walks the two trees and prints each key path whose value differs (floats exactly: the
refactoring this guards must not move a bit), ignoring what a run cannot repeat: wall-clock
times, the version, dates and paths (:data:`IGNORED`). Exit 0 when every shared experiment is
identical, 1 otherwise; experiments present in one folder only are listed and count as a
difference.

One exception to "exactly": in ``stability-map`` a point that decayed (``status`` ``stable``)
fits its growth to a decay down at the noise floor, and its ``growth_ratio``,
``growth_rate_per_s`` and ``growth_rate_se_per_s`` differ between two runs of the same code
(measured: 1e-6 relative in ``growth_ratio``, 3e-5 in the rate, a factor 2 in its standard
error of 1e-7 1/s). Those keys of decayed points are left out of the comparison
(:data:`DECAYED_NOISE`); the point's status and every other key are still compared exactly.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import time
from pathlib import Path

# Keys (at any depth) whose values are the wall clock, the build or the machine, not the
# physics: a run cannot repeat them. Matched against the key's name, case-insensitively.
IGNORED = re.compile(r"wall_time|timings|real_time_factor|testbed_version|^version$|"
                     r"(^|_)date(_|$)|hostname", re.IGNORECASE)

# Per experiment, the keys of a decayed point (a dict whose "status" is "stable") that do not
# repeat on the same code and are not compared (module docstring).
DECAYED_NOISE = {"stability-map": re.compile(r"^growth_ra(te|tio)")}

_ENTRY = ("import sys; sys.argv[0] = 'testbed'; from experiments.console import entry; entry()")


def experiment_names() -> list[str]:
    """The names ``testbed list`` prints, read from its output (so any registry works)."""
    out = subprocess.run([sys.executable, "-c", _ENTRY, "list"], check=True,
                         capture_output=True, text=True).stdout
    return [line.split()[0] for line in out.splitlines() if line[:1].isalpha()]


def run(folder: Path, names: list[str]) -> int:
    folder.mkdir(parents=True, exist_ok=True)
    timings_file = folder / "timings.json"
    timings = json.loads(timings_file.read_text()) if timings_file.exists() else {}
    failed = 0
    for name in names or experiment_names():
        out = folder / name
        if (out / "summary.json").exists():
            print(f"{name}: already there, skipped", flush=True)
            continue
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", _ENTRY, "run", name, "--out", str(out),
                               "--quiet"], capture_output=True, text=True)
        took = time.perf_counter() - start
        timings[name] = {"wall_s": round(took, 1), "exit": proc.returncode}
        timings_file.write_text(json.dumps(timings, indent=1))
        failed += proc.returncode != 0
        print(f"{name}: exit {proc.returncode} in {took:.1f} s", flush=True)
        if proc.returncode != 0:
            print(proc.stderr[-2000:], flush=True)
    return 1 if failed else 0


def _differences(a, b, where: str, noise: re.Pattern | None = None):
    if isinstance(a, dict) and isinstance(b, dict):
        decayed = noise is not None and a.get("status") == b.get("status") == "stable"
        for key in sorted(set(a) | set(b)):
            if IGNORED.search(str(key)) or (decayed and noise.search(str(key))):
                continue
            path = f"{where}.{key}" if where else str(key)
            if key not in a or key not in b:
                yield f"{path}: only in {'B' if key not in a else 'A'}"
            else:
                yield from _differences(a[key], b[key], path, noise)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            yield f"{where}: length {len(a)} != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b, strict=False)):
            yield from _differences(x, y, f"{where}[{i}]", noise)
    elif isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return
    elif type(a) is not type(b) or a != b:
        yield f"{where}: {a!r} != {b!r}"


def compare(first: Path, second: Path) -> int:
    def names(folder):
        return {p.parent.name for p in folder.glob("*/summary.json")}

    a, b = names(first), names(second)
    bad = 0
    for name in sorted(a ^ b):
        print(f"{name}: only in {first if name in a else second}")
        bad += 1
    for name in sorted(a & b):
        diffs = list(_differences(json.loads((first / name / "summary.json").read_text()),
                                  json.loads((second / name / "summary.json").read_text()), "",
                                  DECAYED_NOISE.get(name)))
        print(f"{name}: {'identical' if not diffs else f'{len(diffs)} differences'}")
        for line in diffs[:40]:
            print(f"    {line}")
        bad += bool(diffs)
    print(f"{len(a & b)} compared, {bad} differ or are missing")
    return 1 if bad else 0


def main(argv: list[str]) -> int:
    if len(argv) >= 2 and argv[0] == "run":
        return run(Path(argv[1]), argv[2:])
    if len(argv) == 3 and argv[0] == "compare":
        return compare(Path(argv[1]), Path(argv[2]))
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
