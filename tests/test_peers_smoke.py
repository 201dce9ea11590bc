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
