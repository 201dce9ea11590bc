"""A new user's machine: no Chromium, no artifacts folder yet.

The README's test command must pass there, with the browser tests skipped and
the install hint shown. This runs the browser tests' own conftest in a copy of
`tests/browser` (so that its artifacts folder does not exist yet) with
`chromium` hidden from PATH, whether or not this machine has it.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BROWSER_TESTS = ROOT / "tests" / "browser"


def path_without(program, tmp_path):
    """PATH with every folder that holds `program` replaced by a copy of links to the rest."""
    folders = []
    for k, folder in enumerate(os.environ.get("PATH", "").split(os.pathsep)):
        if not folder or not (Path(folder) / program).exists():
            folders.append(folder)
            continue
        shadow = tmp_path / f"path-{k}"
        shadow.mkdir()
        for entry in Path(folder).iterdir():
            if entry.name != program:
                (shadow / entry.name).symlink_to(entry)
        folders.append(str(shadow))
    return os.pathsep.join(folders)


def test_browser_tests_skip_cleanly_without_chromium(tmp_path):
    copy = tmp_path / "checkout" / "tests" / "browser"
    shutil.copytree(BROWSER_TESTS, copy, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "voila.json", tmp_path / "checkout")
    (tmp_path / "checkout" / "pytest.ini").write_text(
        "[pytest]\nmarkers =\n    browser: the browser tests\n"
    )
    env = dict(os.environ, PATH=path_without("chromium", tmp_path))
    assert shutil.which("chromium", path=env["PATH"]) is None
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", str(copy), "-q", "-p", "no:cacheprovider"],
        cwd=tmp_path / "checkout",
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "Traceback" not in out, out
    summary = out.strip().splitlines()[-1]
    assert "skipped" in summary and "passed" not in summary and "failed" not in summary, out
    assert "chromium is not installed; install it with `apt-get install" in out, out
    assert not (tmp_path / "checkout" / "tests" / "artifacts" / "browser" / "times.txt").exists()
