"""Each script of examples/ runs to the end, in a subprocess, with short durations."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _run(script: str, *args: str) -> str:
    done = subprocess.run([sys.executable, str(EXAMPLES / script), *args], capture_output=True,
                          text=True, timeout=900, cwd=EXAMPLES.parent)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def test_hold_wall_pd_beats_no_wall():
    out = _run("hold_wall_pd.py", "--time-limit-s", "0.3")
    returns = [float(x) for x in re.findall(r"return\s+([\d.]+) of 300", out)]
    depths = [float(x) for x in re.findall(r"deepest\s+([\d.]+) mm", out)]
    assert len(returns) == 2 and len(depths) == 2, out
    assert returns[1] > returns[0] and depths[1] < depths[0]


def test_own_limb_preset():
    out = _run("own_limb_preset.py", "--duration-s", "0.4", "--levels", "0.9")
    rows = re.findall(r"^(default|stronger) wrist\s+0\.90\s+([\d.]+)\s+(\w+)", out, re.M)
    assert [r[0] for r in rows] == ["default", "stronger"], out
    assert all(float(r[1]) > 0 for r in rows)


def test_dask_sweep():
    pytest.importorskip("distributed", reason="dask is not installed (the dev extra has it)")
    out = _run("dask_sweep.py", "--points", "2", "--duration-s", "0.4", "--tolerance", "0.5")
    assert "2 workers" in out and re.search(r"status (ok|no_onset)", out), out
    assert re.search(r"onset_theory\s+(none|[\d.]+)", out), out


def test_trace_to_pandas(tmp_path):
    pytest.importorskip("pandas", reason="pandas is not installed (the dev extra has it)")
    csv = tmp_path / "elbow.csv"
    out = _run("trace_to_pandas.py", "--phase-duration-s", "2", "--out", str(csv))
    slopes = [float(x) for x in re.findall(r"^\d\s+\S+\s+\S+\s+\S+\s+([\d.]+)$", out, re.M)]
    assert len(slopes) == 3, out
    # co-contraction stiffens the elbow: the torque/angle slope rises phase by phase
    assert slopes[0] < slopes[1] < slopes[2], out
    header = csv.read_text().splitlines()[0]
    assert header.startswith("time_s,applied_torque[N m],angle[rad]")
