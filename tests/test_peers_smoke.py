"""benchmarks/peers.py still runs: its smallest workloads, lesson alone (no timing asserts)."""

import importlib.util
import json
from pathlib import Path

import pytest

PEERS = Path(__file__).resolve().parents[1] / "benchmarks" / "peers.py"


@pytest.fixture(scope="module")
def peers():
    spec = importlib.util.spec_from_file_location("peers_bench", PEERS)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_smoke_lesson_only(peers, tmp_path, capsys):
    results = peers.main(["--smoke", "--only", "lesson,python", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "| workload |" in out
    assert not results["failed_checks"]
    names = {name for w in results["workloads"].values() for name in w["median"]}
    assert "Python loop" in names and any(n.startswith("lesson") for n in names)
    saved = json.loads((tmp_path / "peers.json").read_text())
    assert set(saved["workloads"]) == set(results["workloads"])
    assert saved["memory"]["rays"] == 1000


def test_python_loop_matches_lesson(peers):
    """The plain-Python baseline traces exercise 4's published path."""
    from lesson.tracer.exercises import PUBLISHED_POINTS, PUBLISHED_TRIANGLES

    tris, _, p0, v0 = peers.exercise("exercise4.json")
    points, prims = peers.python_path(tris, p0, v0)
    assert [k + 1 for k in prims] == list(PUBLISHED_TRIANGLES)
    assert abs(points - PUBLISHED_POINTS).max() < 1e-4


def test_unknown_family_refused(peers):
    with pytest.raises(SystemExit):
        peers.main(["--smoke", "--only", "povray"])


def test_mesh_crossover_runs():
    """benchmarks/mesh_crossover.py runs (with numba, its plain-Python columns in a
    child with LESSON_NUMBA=0): a row of rates per face count, those without numba
    measured whether numba is installed or not."""
    import os
    import subprocess
    import sys

    script = PEERS.parent / "mesh_crossover.py"
    env = {**os.environ, "PYTHONPATH": str(PEERS.parents[1])}
    out = subprocess.run([sys.executable, str(script), "--rays", "60", "--faces", "2,8"],
                         capture_output=True, text=True, env=env, timeout=600)  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    rows = [line.split() for line in out.stdout.splitlines()[2:]]
    assert [row[0] for row in rows] == ["2", "8"]
    for row in rows:
        rates = [float(x) for x in row[1:]]
        assert len(rates) == 5
        python_columns = rates[2:]  # numpy brute force, the tree as Python: always measured
        assert all(r > 0 for r in python_columns), row


@pytest.mark.parametrize("how", [[], ["--first-hits"], ["--mesh"]])
def test_lanes_crossover_runs(how):
    """benchmarks/lanes_crossover.py runs (it needs numba), for Triangles by trace_many
    and by first_hits and for a Mesh: a row per triangle count, after checking that the
    lanes and the one-ray path give the same bits."""
    import os
    import subprocess
    import sys

    from lesson.tracer.engine import tracer

    if not tracer.COMPILED:
        pytest.skip("numba is not installed")
    script = PEERS.parent / "lanes_crossover.py"
    env = {**os.environ, "PYTHONPATH": str(PEERS.parents[1])}
    out = subprocess.run([sys.executable, str(script), "--rays", "3000", "--triangles", "2,9",
                          "--rounds", "1", *how], capture_output=True, text=True, env=env,
                         timeout=600)  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    rows = [line.split() for line in out.stdout.splitlines()[2:-1]]
    assert [row[0] for row in rows] == ["2", "9"]
    assert all(float(x) > 0 for row in rows for x in row[1:4])
