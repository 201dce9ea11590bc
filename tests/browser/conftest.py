"""Fixtures for the browser tests: JupyterLab, Voila and headless Chromium.

What a test gets (all on 127.0.0.1, nothing from the internet):

- `lab` / `voila`: a JupyterLab or Voila server for the whole session, on a
  free port with a random token, run from a copy of the course notebooks, with
  private JUPYTER_* / IPYTHONDIR / TMPDIR folders under BUILD. The server is
  stopped by its process id (SIGTERM, then SIGKILL) and the kernels it started
  are killed by process id too.
- `browser`: Debian's Chromium, driven headless through Playwright's Python
  API (`executable_path`; Playwright's own browser download is never used).
- `page`: a fresh context and page per test, where every request that does not
  go to a loopback address is aborted (and counted), with default timeouts so
  that every wait is bounded.
- `shot(step)`: a screenshot of the page, saved as ARTIFACTS/<test>-<nn>-<step>.png.

Without Chromium (or the Python packages) every test under tests/browser is
skipped with a message saying what to install; the rest of the suite runs.
"""

import importlib.util
import json
import os
import re
import shutil
import urllib.error
from pathlib import Path

import pytest
from _harness import (
    ACTION_S,
    ARTIFACTS,
    BUILD,
    BUILDS,
    CHROMIUM_ARGS,
    NAVIGATION_S,
    NOTEBOOK_DIRS,
    ROOT,
    STALLS,
    Server,
    _alive,
    _is_loopback,
)

HERE = Path(__file__).resolve().parent

INSTALL_CHROMIUM = "apt-get install -y chromium fonts-dejavu-core fonts-liberation"
INSTALL_PYTHON = 'python -m pip install -e ".[test]"'
PYTHON_PACKAGES = ("playwright", "voila", "jupyterlab", "ipykernel", "nbformat")


def _missing():
    """What this machine lacks for the browser tests, as an install hint, or None."""
    if shutil.which("chromium") is None:
        return f"chromium is not installed; install it with `{INSTALL_CHROMIUM}`"
    lacking = [name for name in PYTHON_PACKAGES if importlib.util.find_spec(name) is None]
    if lacking:
        return f"missing Python packages {', '.join(lacking)}; install them with `{INSTALL_PYTHON}`"
    return None


def pytest_collection_modifyitems(config, items):
    """Mark every test in tests/browser `browser`, and skip them all when Chromium is absent."""
    reason = _missing()
    for item in items:
        if HERE not in Path(str(item.path)).resolve().parents:
            continue
        item.add_marker(pytest.mark.browser)
        if reason:
            item.add_marker(pytest.mark.skip(reason=f"browser tests skipped: {reason}"))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Keep each phase's report on the item, so that `page` can tell that its test failed."""
    outcome = yield
    report = outcome.get_result()
    setattr(item, f"report_{report.when}", report)
    if HERE not in Path(str(item.path)).resolve().parents:
        return
    if report.skipped:  # a skipped test still reports a teardown: leave it out of the times
        SKIPPED.add(item.nodeid)
    elif item.nodeid not in SKIPPED:
        TIMES[item.nodeid] = TIMES.get(item.nodeid, 0.0) + report.duration


TIMES = {}  # seconds per browser test that ran, setup + call + teardown
SKIPPED = set()


def pytest_terminal_summary(terminalreporter):
    reason = _missing()
    if reason and SKIPPED:  # say how to get them, not only that they were skipped
        terminalreporter.section("browser tests")
        terminalreporter.write_line(f"{len(SKIPPED)} browser tests skipped: {reason}")
    if TIMES:
        terminalreporter.section("browser test times (setup + call + teardown)")
        lines = [f"{seconds:6.1f} s  {nodeid}" for nodeid, seconds in TIMES.items()]
        for line in lines:
            terminalreporter.write_line(line)
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        (ARTIFACTS / "times.txt").write_text("\n".join(lines) + "\n")
    if STALLS:
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        terminalreporter.section("Voila stalls")
        for line in STALLS:
            terminalreporter.write_line(line)
        with open(ARTIFACTS / "voila-stalls.txt", "a") as log:
            log.write("".join(line + "\n" for line in STALLS))


@pytest.fixture(scope="session")
def build():
    """BUILD, emptied, with a copy of the course notebooks in BUILD/work."""
    for stale in BUILDS.glob("pid-*"):  # left by a run that was killed
        if not _alive(int(stale.name[4:])):
            shutil.rmtree(stale, ignore_errors=True)
    shutil.rmtree(BUILD, ignore_errors=True)
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    work = BUILD / "work"
    work.mkdir(parents=True)
    for name in NOTEBOOK_DIRS:
        if (ROOT / name).is_dir():
            shutil.copytree(
                ROOT / name,
                work / name,
                ignore=shutil.ignore_patterns(".ipynb_checkpoints", "__pycache__"),
            )
    shutil.copytree(ROOT / "lesson" / "examples", work / "examples")
    # Voila reads voila.json from its working directory: the course's own settings.
    if (ROOT / "voila.json").exists():
        shutil.copy(ROOT / "voila.json", work / "voila.json")
    yield BUILD
    shutil.rmtree(BUILD, ignore_errors=True)


@pytest.fixture(scope="session")
def lab(build):
    """A JupyterLab server on the copy of the notebooks."""
    server = Server(
        "jupyterlab",
        lambda port, token: [
            "-m",
            "jupyterlab",
            "--no-browser",
            "--ip=127.0.0.1",
            f"--port={port}",
            "--ServerApp.port_retries=0",
            f"--IdentityProvider.token={token}",
            "--ServerApp.allow_root=True",
            f"--ServerApp.root_dir={build / 'work'}",
            "--LabApp.expose_app_in_browser=True",
            "--LabApp.news_url=",
        ],
        build / "work",
        "/api/status",
    )
    yield server
    server.stop()


@pytest.fixture(scope="session")
def voila(build):
    """A Voila server on the copy of the notebooks, run there so that it reads the course's voila.json."""
    server = Server(
        "voila",
        lambda port, token: [
            "-m",
            "voila",
            "--no-browser",
            f"--port={port}",
            "--Voila.ip=127.0.0.1",
            "--Voila.port_retries=0",
            f"--Voila.token={token}",
            str(build / "work"),
        ],
        build / "work",
        "/",
    )
    yield server
    server.stop()


# === The browser === #


@pytest.fixture(scope="session")
def browser(build):
    from playwright.sync_api import sync_playwright

    # Playwright's driver makes the fresh profile under its TMPDIR, and Chromium
    # keeps crash reports under XDG_CONFIG_HOME: both go under BUILD.
    private = {
        "TMPDIR": BUILD / "tmp",
        "XDG_CONFIG_HOME": BUILD / "xdg-config",
        "XDG_CACHE_HOME": BUILD / "xdg-cache",
    }
    saved = {var: os.environ.get(var) for var in private}
    for var, folder in private.items():
        folder.mkdir(parents=True, exist_ok=True)
        os.environ[var] = str(folder)
    try:  # the driver copies the environment when it starts
        pw = sync_playwright().start()
    finally:
        for var, value in saved.items():
            if value is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = value
    env = dict(os.environ, **{var: str(folder) for var, folder in private.items()})
    try:
        chromium = pw.chromium.launch(
            executable_path=shutil.which("chromium"),
            headless=True,
            args=CHROMIUM_ARGS,
            env=env,
            timeout=NAVIGATION_S * 1000,
        )
        yield chromium
        chromium.close()
    finally:
        pw.stop()


@pytest.fixture
def page(browser, request):
    """A new page in a new context that may only talk to 127.0.0.1."""
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    context.set_default_timeout(ACTION_S * 1000)
    context.set_default_navigation_timeout(NAVIGATION_S * 1000)
    blocked = []

    def only_loopback(route):
        if _is_loopback(route.request.url):
            route.continue_()
        else:  # e.g. Voila's FontAwesome stylesheet on a CDN: the icons render without it
            blocked.append(route.request.url)
            route.abort()

    context.route("**/*", only_loopback)
    pg = context.new_page()
    errors = []
    pg.on("pageerror", lambda exc: errors.append(str(exc)))
    pg.blocked_requests, pg.page_errors = blocked, errors
    yield pg
    report = getattr(request.node, "report_call", None)
    if report is not None and report.failed:  # what the page showed when the test gave up
        try:
            pg.screenshot(path=str(ARTIFACTS / f"{_test_name(request)}-failed.png"))
        except Exception as exc:  # a dead page must not hide the test's own error
            print(f"no screenshot of the failure: {exc}")
    context.close()
    if blocked:
        (ARTIFACTS / f"{_test_name(request)}-blocked.txt").write_text("\n".join(blocked) + "\n")


def _test_name(request):
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", request.node.name).strip("_")


@pytest.fixture
def shot(page, request):
    """shot(step): save a screenshot of the page as ARTIFACTS/<test>-<nn>-<step>.png."""
    count = [0]

    def take(step):
        count[0] += 1
        path = ARTIFACTS / f"{_test_name(request)}-{count[0]:02d}-{step}.png"
        page.screenshot(path=str(path))
        return path

    return take


@pytest.fixture
def voila_kernels(voila):
    """Kernel ids registered here are shut down on Voila when the test ends."""
    kernels = []
    yield kernels
    for kernel_id in kernels:
        try:
            voila.request(f"/voila/api/shutdown/{kernel_id}", method="POST")
        except (urllib.error.URLError, OSError):
            pass


@pytest.fixture
def lab_shutdown(lab):
    """Shut down every JupyterLab session (and so its kernel) when the test ends."""
    yield
    status, body = lab.request("/api/sessions")
    for session in json.loads(body):
        lab.request(f"/api/sessions/{session['id']}", method="DELETE")
