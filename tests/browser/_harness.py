"""The browser tests' machinery: servers stopped by pid, and a lesson panel driven like a student.

conftest.py turns these into fixtures; the test modules call `open_lab`,
`open_voila` and `run_panel`.
"""

import json
import os
import re
import secrets
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = ROOT / "tests" / "artifacts" / "browser"
# One build folder per pytest process: two runs on one checkout (CI and a
# developer) must not share or delete each other's servers' folders. pytest
# never collects from a folder named build (its norecursedirs).
BUILDS = ROOT / "tests" / "artifacts" / "build"
BUILD = BUILDS / f"pid-{os.getpid()}"

# Headless Chromium as seen to work here: no sandbox (root in a container), no
# GPU, and none of the background traffic a fresh profile would start.
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
]

# Every wait is bounded: a Playwright action or expectation gives up after
# ACTION_S, a navigation after NAVIGATION_S, a server start after START_S.
ACTION_S = 20
NAVIGATION_S = 30
START_S = 60
STOP_S = 10

# The notebooks the course ships; a test copies both folders (and the examples
# they may open) so that JupyterLab's autosave never touches the checkout.
NOTEBOOK_DIRS = ("solutions", "notebooks")

STALLS = []  # Voila stalls seen in this session, printed in the terminal summary

# voila.json (the course's Voila settings, read by `voila` run from the
# checkout) stops a cell after this many seconds, so that an app never hangs.
VOILA_TIMEOUT = json.loads((ROOT / "voila.json").read_text())["VoilaExecutor"]["timeout"]


# === Processes === #


def free_port():
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _descendants(pid):
    """Process ids of every living descendant of `pid`, read from /proc."""
    parent = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                # The command name in field 2 may hold spaces: split after its ')'.
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            parent[int(entry.name)] = int(fields[1])
    found, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        found += kids
        todo += kids
    return found


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is dead but still answers kill(pid, 0)
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _terminate(pids, wait_s):
    """SIGTERM each pid, wait up to wait_s for them to go, then SIGKILL what is left."""
    for pid in pids:
        try:
            os.kill(pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.1)
    for pid in pids:
        if _alive(pid):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


class Server:
    """A Jupyter-style server started as a child process and stopped by its pid.

    options(port, token) gives the arguments after the Python executable; the
    server gets a free port on 127.0.0.1, a random token and the environment
    of `_env()`, and is ready when `ready_path` answers 200.
    """

    def __init__(self, name, options, cwd, ready_path):
        port, self.token = free_port(), secrets.token_hex(16)
        self.name, self.base = name, f"http://127.0.0.1:{port}"
        self.log_path = BUILD / f"{name}.log"
        self._log = open(self.log_path, "w")
        self.proc = subprocess.Popen(
            [sys.executable, *options(port, self.token)],
            cwd=cwd,
            env=_env(),
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
        )
        self._wait_ready(ready_path)

    def url(self, path, **query):
        query["token"] = self.token
        return f"{self.base}/{path.lstrip('/')}?{urllib.parse.urlencode(query)}"

    def request(self, path, method="GET", timeout=10):
        """An authenticated HTTP request to the server; returns (status, body)."""
        req = urllib.request.Request(
            self.base + path, method=method, headers={"Authorization": f"token {self.token}"}
        )
        with urllib.request.urlopen(req, timeout=timeout) as resp:
            return resp.status, resp.read()

    def log_tail(self, n=40):
        self._log.flush()
        return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-n:])

    def _wait_ready(self, path):
        deadline = time.monotonic() + START_S
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(
                    f"{self.name} exited with {self.proc.returncode}:\n{self.log_tail()}"
                )
            try:
                if self.request(path, timeout=2)[0] == 200:
                    return
            except (urllib.error.URLError, ConnectionError, OSError):
                pass
            time.sleep(0.25)
        self.stop()
        raise RuntimeError(f"{self.name} did not answer within {START_S} s:\n{self.log_tail()}")

    def stop(self):
        """SIGTERM the server, SIGKILL it after STOP_S, then kill any kernel it left behind."""
        kids = _descendants(self.proc.pid)
        _terminate([self.proc.pid], STOP_S)
        self.proc.wait(timeout=5)
        _terminate([k for k in kids if _alive(k)], 2)
        self._log.close()


def _env():
    """The environment of the servers: private Jupyter folders and TMPDIR under BUILD."""
    env = dict(os.environ)
    dirs = {
        "JUPYTER_CONFIG_DIR": "jupyter-config",
        "JUPYTER_DATA_DIR": "jupyter-data",
        "JUPYTER_RUNTIME_DIR": "jupyter-runtime",
        "JUPYTERLAB_SETTINGS_DIR": "lab-settings",
        "JUPYTERLAB_WORKSPACES_DIR": "lab-workspaces",
        "IPYTHONDIR": "ipython",
        "TMPDIR": "tmp",
    }
    for var, name in dirs.items():
        (BUILD / name).mkdir(parents=True, exist_ok=True)
        env[var] = str(BUILD / name)
    env.pop("JUPYTER_PATH", None)
    env.pop("JUPYTER_CONFIG_PATH", None)
    env["PYTHONUNBUFFERED"] = "1"
    # JupyterLab would otherwise ask the internet for news and updates and show toasts.
    notes = BUILD / "lab-settings" / "@jupyterlab" / "apputils-extension"
    notes.mkdir(parents=True, exist_ok=True)
    (notes / "notification.jupyterlab-settings").write_text(
        json.dumps({"fetchNews": "false", "checkForUpdates": False})
    )
    return env


def _is_loopback(url):
    host = urllib.parse.urlsplit(url).hostname or ""
    return host in ("127.0.0.1", "localhost", "::1")


# === Driving a widget panel (the same in JupyterLab and in Voila) === #


class Stall(AssertionError):
    """Voila stopped making progress on "Executing k of n"."""


def wait_until(what, predicate, timeout_s, interval_s=0.1):
    """Poll predicate() until it returns something truthy, and return that.

    After timeout_s fail, naming `what` (a string, or a function giving one
    at that moment, to say what the page showed when the wait gave up).
    """
    deadline = time.monotonic() + timeout_s
    while True:
        result = predicate()
        if result:
            return result
        if time.monotonic() > deadline:
            raise AssertionError(
                f"gave up after {timeout_s} s waiting for {what() if callable(what) else what}"
            )
        time.sleep(interval_s)


def readout_lines(text):
    """The readout's text as a list of lines, trailing blanks dropped."""
    return [line.rstrip() for line in text.strip("\n").splitlines()]


class Panel:
    """One lesson panel on a page: its sliders, its readout and its picture.

    `scope` is a locator for the part of the page that holds the panel (the
    notebook in JupyterLab, the page body in Voila); the panel is the one
    `.lesson-readout` in it.
    """

    def __init__(self, page, scope, first=None):
        if first is not None:
            # A notebook with several panels: the one whose box holds the slider `first`.
            label = page.locator(
                ".widget-label", has_text=re.compile(rf"^\s*{re.escape(first)}\s*$")
            )
            scope = (
                scope.locator(".widget-vbox")
                .filter(has=label)
                .filter(has=page.locator(".lesson-readout"))
            )
        self.page, self.scope = page, scope
        self.readout = scope.locator(".lesson-readout")
        self.images = scope.locator(".widget-output img")

    def slider(self, description):
        label = self.page.locator(
            ".widget-label", has_text=re.compile(rf"^\s*{re.escape(description)}\s*$")
        )
        slider = self.scope.locator(".widget-slider").filter(has=label)
        assert slider.count() == 1, f"expected one slider {description!r}, found {slider.count()}"
        return slider

    def descriptions(self):
        return [
            s.strip() for s in self.scope.locator(".widget-slider .widget-label").all_inner_texts()
        ]

    def shown_value(self, description):
        """The number in the slider's readout box, as text (what the student reads)."""
        return self.slider(description).locator(".widget-readout").inner_text().strip()

    def text(self):
        return "\n".join(readout_lines(self.readout.inner_text()))

    def picture(self):
        """The `src` of every image in the panel's outputs: it changes when the figure is redrawn."""
        return tuple(img.get_attribute("src") or "" for img in self.images.all())

    def wait_ready(self, timeout_s):
        def ready():
            if self.readout.count() != 1:
                return False
            self.readout.scroll_into_view_if_needed()  # text out of view may read empty
            return self.text() and any(self.picture())

        wait_until("the panel's readout and picture", ready, timeout_s)

    def press(self, description, key, times):
        """Focus the slider's handle and press `key` `times` times, as a student would."""
        handle = self.slider(description).locator(".noUi-handle")
        handle.focus()
        for _ in range(times):
            self.page.keyboard.press(key)

    def drag(self, description, fraction):
        """Drag the slider's handle with the mouse to `fraction` (0..1) of its track."""
        slider = self.slider(description)
        slider.scroll_into_view_if_needed()  # the mouse only reaches what is on screen
        handle = slider.locator(".noUi-handle").bounding_box()
        track = slider.locator(".noUi-target").bounding_box()
        assert handle and track, f"slider {description!r} is not on screen"
        y = handle["y"] + handle["height"] / 2
        self.page.mouse.move(handle["x"] + handle["width"] / 2, y)
        self.page.mouse.down()
        self.page.mouse.move(track["x"] + fraction * track["width"], y, steps=8)
        self.page.mouse.up()

    def wait_redrawn(self, old_picture, expected_text, timeout_s):
        """Wait until the readout says `expected_text` and the picture differs from old_picture
        and has stopped changing (the last callback has drawn)."""
        expected = "\n".join(readout_lines(expected_text))
        wait_until(
            lambda: f"the readout to read\n{expected}\nit reads\n{self.text()}",
            lambda: self.text() == expected,
            timeout_s,
        )
        wait_until("the picture to be redrawn", lambda: self.picture() != old_picture, timeout_s)
        settled = [self.picture(), time.monotonic()]

        def stable():
            now = self.picture()
            if now != settled[0]:
                settled[:] = [now, time.monotonic()]
            return time.monotonic() - settled[1] > 0.5

        wait_until("the picture to settle", stable, timeout_s)
        assert self.text() == expected


def open_lab(page, lab, path, timeout_s=45, cell=None, first=None):
    """Open `path` in JupyterLab, wait for an idle kernel, clear and run all cells; returns its Panel.

    In a notebook with several panels, `cell` is a piece of the source of the
    panel's cell (scrolled to) and `first` the description of one of its sliders."""
    page.goto(lab.url(f"lab/tree/{path}", reset=""), wait_until="domcontentloaded")
    current = (
        "() => { const app = window.jupyterapp; if (!app) return null;\n"
        "        const w = app.shell.currentWidget;\n"
        f"        return w && w.context && w.context.path === {json.dumps(path)} "
        "&& w.sessionContext ? w : null; }"
    )
    # The toolbar can say idle before a kernel exists: ask the session itself.
    page.wait_for_function(
        f"""() => {{ const w = ({current})(); if (!w || !w.context.isReady) return false;
        const k = w.sessionContext.session && w.sessionContext.session.kernel;
        return !!k && k.connectionStatus === 'connected' && k.status === 'idle'; }}""",
        timeout=timeout_s * 1000,
    )
    # Clearing resets the stored execution counts, so that "every code cell has a count"
    # below means this run executed it. The run is started, not awaited (evaluate has no timeout).
    page.evaluate("""() => { const app = window.jupyterapp; app.shell.collapseLeft();
        app.commands.execute('notebook:clear-all-cell-outputs').then(
            () => app.commands.execute('notebook:run-all-cells')); return true; }""")
    done = page.wait_for_function(
        f"""() => {{ const w = ({current})(); if (!w) return false;
        const cells = w.content.widgets.filter(c => c.model.type === 'code');
        const failed = cells.find(c => {{
            const tags = c.model.getMetadata('tags') || [];
            if (tags.includes('raises-exception')) return false;
            for (let i = 0; i < c.model.outputs.length; i++)
                if (c.model.outputs.get(i).type === 'error') return true;
            return false; }});
        if (failed) {{ const o = failed.model.outputs.toJSON().find(o => o.output_type === 'error');
            return 'error in cell ' + (cells.indexOf(failed) + 1) + ': ' + o.ename + ': ' + o.evalue; }}
        const k = w.sessionContext.session.kernel;
        return cells.every(c => c.model.executionCount !== null) && k.status === 'idle' ? 'ok' : false; }}""",
        timeout=timeout_s * 1000,
    ).json_value()
    assert done == "ok", f"{path} in JupyterLab: {done}"
    # Scroll to the first cell that shows a widget, as a student would: JupyterLab
    # skips rendering cells out of view (its windowing), so their text reads empty.
    page.evaluate(f"""() => {{ const w = ({current})(); const cell = {json.dumps(cell)};
        const i = w.content.widgets.findIndex(c => c.model.type === 'code' &&
            (cell === null || c.model.sharedModel.getSource().includes(cell)) &&
            c.model.outputs.toJSON().some(o => o.data && o.data['application/vnd.jupyter.widget-view+json']));
        if (i >= 0) {{ w.content.activeCellIndex = i; w.content.scrollToItem(i, 'start'); }}
        return i; }}""")
    panel = Panel(page, page.locator(".jp-NotebookPanel:not(.lm-mod-hidden)"), first)
    panel.wait_ready(ACTION_S)
    return panel


def _kernel_id(config, timeout_s):
    """The kernel id in Voila's page config (the locator of its script): the page
    streams, and the script may be attached before its text has come (it once read
    as blank, and json.loads failed the test)."""
    deadline = time.monotonic() + timeout_s
    while True:
        text = config.text_content()
        try:
            return json.loads(text)["kernelId"]
        except (ValueError, KeyError):
            if time.monotonic() > deadline:
                raise AssertionError(f"Voila's page config held no kernel id: {text!r}") from None
            time.sleep(0.1)


def open_voila(page, voila, path, kernels, stall_s=6, timeout_s=50, first=None):
    """Open `path` as a Voila app and wait for its panel; returns (Panel, stalls).

    `first`: as for open_lab, in a notebook with several panels.

    The id of each kernel Voila starts for the page is appended to `kernels`
    (see the `voila_kernels` fixture, which shuts them down).

    Voila streams the page while it runs the notebook and shows "Executing k
    of n". If that text stays the same for stall_s seconds (the slowest course
    cell takes about 2 s; stall_s must stay below VOILA_TIMEOUT) the run has stalled: the stall is recorded in
    `stalls` and STALLS (printed in the terminal summary). The test then waits
    as a student would, for voila.json's cell timeout (VOILA_TIMEOUT) plus 5 s:
    if the run goes on, the note says it recovered; if Voila gives up on the
    cell (its timeout message) or nothing happens, the page is reloaded once,
    which gets a new kernel. A second failure fails the test with the notes.
    """
    stalls = []
    for attempt in (1, 2):
        page.goto(voila.url(f"voila/render/{path}"), wait_until="commit")
        start = last_change = time.monotonic()
        config = page.locator("#jupyter-config-data")
        config.wait_for(state="attached", timeout=NAVIGATION_S * 1000)
        kernels.append(_kernel_id(config, NAVIGATION_S))
        last_text, stalled = None, None
        panel = Panel(page, page.locator("body"), first)

        def note(what, attempt=attempt, start=start):
            line = f"{path}: {what} (attempt {attempt}, {time.monotonic() - start:.0f} s after loading)"
            stalls.append(line)
            STALLS.append(line)

        while True:
            finished = page.locator("#loading").count() == 0
            if finished and panel.readout.count() == 1:
                panel.wait_ready(ACTION_S)
                return panel, stalls
            if finished and page.get_by_text("Cell execution timed out").count():
                note(f"Voila stopped the cell after '{stalled}' at its {VOILA_TIMEOUT} s timeout")
                break
            # all_inner_texts does not wait: the element goes when Voila finishes.
            text = "".join(page.locator("#loading_text").all_inner_texts()).strip()
            now = time.monotonic()
            if text != last_text:
                if stalled:
                    note(
                        f"Voila stalled on '{stalled}' and went on by itself after "
                        f"{now - last_change:.0f} s"
                    )
                    stalled = None
                last_text, last_change = text, now
            if not stalled and text.startswith("Executing") and now - last_change > stall_s:
                stalled = text
            if stalled and now - last_change > VOILA_TIMEOUT + 5:
                note(
                    f"Voila stalled on '{stalled}' for {now - last_change:.0f} s, past its timeout"
                )
                break
            if now - start > timeout_s and not stalled:
                raise AssertionError(
                    f"{path} in Voila: no panel after {timeout_s} s; page shows "
                    f"{text or page.locator('body').inner_text()[:500]!r}"
                )
            time.sleep(0.1)
    raise Stall(f"{path} in Voila did not finish twice:\n" + "\n".join(stalls))


# === The scenario every panel test runs === #


class Slider:
    """What the course promises about one slider: its description, default and range."""

    def __init__(self, description, keyword, default, lo, hi, step):
        self.description, self.keyword = description, keyword
        self.default, self.lo, self.hi, self.step = default, lo, hi, step

    def snap(self, x):
        """The slider value nearest to x: lo plus a whole number of steps, within [lo, hi]."""
        k = round((x - self.lo) / self.step)
        return min(max(self.lo + k * self.step, self.lo), self.hi)

    def __repr__(self):
        return f"Slider({self.description!r} -> {self.keyword})"


def shown_number(shown):
    """The number in a slider's box; d3-format writes negatives with U+2212, not '-'."""
    return float(shown.replace("\u2212", "-"))


def _shown_close(shown, value):
    """Whether the text `shown` in a slider's box is `value` rounded to the digits it shows."""
    digits = len(shown.split(".")[1]) if "." in shown else 0
    return abs(shown_number(shown) - value) <= 0.5 * 10.0**-digits + 1e-9


def _resolution(shown):
    digits = len(shown.split(".")[1]) if "." in shown else 0
    return 10.0**-digits


def run_panel(panel, sliders, readout, keyboard, drag, shot, timeout_s=ACTION_S):
    """Check a panel as a student uses it: the defaults, a slider moved by keys, one dragged.

    sliders: the panel's Slider list; readout(**values) -> the text the panel
    must show; keyboard = (description, key, times); drag = (description,
    fraction of the track). After each move the slider must show the new value
    and the readout must become readout(...) of the new values, with the
    picture redrawn.
    """
    values = {s.keyword: s.default for s in sliders}
    by_name = {s.description: s for s in sliders}
    assert sorted(panel.descriptions()) == sorted(by_name), (
        f"the panel's sliders are {panel.descriptions()}, the course documents {sorted(by_name)}"
    )
    for s in sliders:
        shown = panel.shown_value(s.description)
        assert _shown_close(shown, s.default), f"{s} shows {shown}, documented default {s.default}"
        assert _resolution(shown) <= s.step + 1e-12, (
            f"{s} shows {shown}: fewer digits than its step {s.step}, so its value cannot be read"
        )
    first = readout(**values)
    assert panel.text() == "\n".join(readout_lines(first)), "the readout at the defaults"
    shot("loaded")

    # A student tabs to the slider and presses an arrow key.
    description, key, times = keyboard
    s = by_name[description]
    sign = {"ArrowRight": 1, "ArrowUp": 1, "ArrowLeft": -1, "ArrowDown": -1}[key]
    target = min(max(s.default + sign * times * s.step, s.lo), s.hi)
    before = (panel.text(), panel.picture())
    panel.press(description, key, times)
    wait_until(
        f"{s} to show {target}",
        lambda: _shown_close(panel.shown_value(description), target),
        timeout_s,
    )
    values[s.keyword] = target
    expected = readout(**values)
    panel.wait_redrawn(before[1], expected, timeout_s)
    assert panel.text() != before[0], f"moving {s} to {target} did not change the numbers"
    shot("keyboard")

    # The same student drags another slider with the mouse.
    description, fraction = drag
    s = by_name[description]
    aim = s.lo + fraction * (s.hi - s.lo)
    before = (panel.text(), panel.picture())
    panel.drag(description, fraction)
    # The box shows the value the handle was dropped at; the kernel got the same value.
    shown = wait_until(
        f"{s} to leave {values[s.keyword]}",
        lambda: (
            (v := panel.shown_value(description)) and not _shown_close(v, values[s.keyword]) and v
        ),
        timeout_s,
    )
    time.sleep(0.3)  # the last mouse move may still be on its way
    shown = panel.shown_value(description)
    dropped = s.snap(shown_number(shown))
    assert _shown_close(shown, dropped), f"{s} shows {shown}, not a value on its steps"
    assert abs(dropped - aim) <= 0.05 * (s.hi - s.lo) + s.step, (
        f"dragged {s} to {fraction:.0%} of its track ({aim}), it shows {shown}"
    )
    values[s.keyword] = dropped
    expected = readout(**values)
    panel.wait_redrawn(before[1], expected, timeout_s)
    assert panel.text() != before[0], f"dragging {s} to {shown} did not change the numbers"
    shot("drag")
    return values
