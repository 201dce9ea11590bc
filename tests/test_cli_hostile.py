"""The command line against hostile bytes and arguments (issue 8, "Reliability").

Any bytes as a scene file give the right answer or one line on stderr naming
the file and what is wrong, exit status 2, never a traceback. In-process
(`cli.main`) where that is enough, subprocesses for what needs a process:
the locale, a broken pipe, /dev/zero, SIGINT, a missing mpmath.
"""

import importlib.util
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from lesson import cli
from lesson.numerics import report, tables
from lesson.tracer import scenefile
from lesson.tracer.scenefile import MAX_BOUNCES, MAX_BYTES, SceneFileError, load_scene

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
ENV.pop("LESSON_DEBUG", None)

GOOD = {
    "description": "Two mirror spheres",
    "objects": [
        {"type": "sphere", "center": [0, 0, 0], "r": 1},
        {"type": "sphere", "center": [3, 0, 0], "r": 1},
    ],
    "ray": {"p0": [1.5, 0.5, 0], "v0": [1, 0, 0]},
    "max_bounces": 10,
}
GOOD_TEXT = json.dumps(GOOD)
# Two parallel mirrors and a ray at right angles to them: it never escapes.
TRAPPED = {
    "objects": [
        {"type": "plane", "point": [0, 0, 0], "normal": [0, 0, 1]},
        {"type": "plane", "point": [0, 0, 1], "normal": [0, 0, 1]},
    ],
    "ray": {"p0": [0.3, 0.2, 0.5], "v0": [0, 0, 1]},
    "max_bounces": 1000,
}


def good_output():
    return cli_run(write(GOOD_TEXT.encode()))


_counter = iter(range(10**9))
_tmp = None


@pytest.fixture(autouse=True)
def _tmpdir(tmp_path):
    global _tmp
    _tmp = tmp_path
    yield


def write(data, name=None):
    path = _tmp / (name or f"scene{next(_counter)}.json")
    path.write_bytes(data)
    return path


def cli_run(*args, capsys=None):
    """cli.main in-process: (status, stdout, stderr)."""
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = cli.main(["trace", *map(str, args)])
        except SystemExit as e:
            status = e.code
    return status, out.getvalue(), err.getvalue()


def assert_one_line_error(status, out, err, *words, name=None):
    assert status == 2, (status, out, err)
    assert out == ""
    assert "Traceback" not in err
    assert err.endswith("\n") and err.count("\n") == 1, err
    for word in words:
        assert word.lower() in err.lower(), (word, err)
    if name is not None:
        assert str(name) in err, err


def subprocess_lesson(*args, **kw):
    kw.setdefault("timeout", 60)
    kw.setdefault("env", ENV)
    return subprocess.run([sys.executable, "-m", "lesson", *args], capture_output=True, **kw)


# === Encodings === #

UMLAUT = {**GOOD, "description": "Zwei Spiegelkugeln, gemäß Übung 6 – ≥ 2 Stöße"}


@pytest.mark.parametrize(
    "encode",
    [
        lambda t: t.encode("utf-8"),
        lambda t: b"\xef\xbb\xbf" + t.encode("utf-8"),  # Notepad's UTF-8 with a BOM
        lambda t: t.encode("utf-16"),  # PowerShell's >: BOM + UTF-16 LE
        lambda t: b"\xfe\xff" + t.encode("utf-16-be"),
        lambda t: b"\xff\xfe" + t.encode("utf-16-le"),
        lambda t: t.encode("utf-32"),
        lambda t: (
            b"\xef\xbb\xbf"
            + json.dumps(json.loads(t), indent=2, ensure_ascii=False)
            .replace("\n", "\r\n")
            .encode("utf-8")
        ),  # Notepad: a BOM and CRLF
    ],
    ids=["utf8", "utf8-bom", "utf16", "utf16-be", "utf16-le", "utf32", "utf8-bom-crlf"],
)
def test_encodings_give_the_right_answer(encode):
    expected = good_output()
    assert expected[0] == 0 and "bounce(s)" in expected[1]
    got = cli_run(write(encode(json.dumps(UMLAUT, ensure_ascii=False))))
    assert got == expected


@pytest.mark.parametrize("encoding", ["utf-8", "utf-8-sig", "utf-16"])
def test_umlaut_under_the_c_locale(tmp_path, encoding):
    path = tmp_path / "szene-ü.json"
    path.write_bytes(json.dumps(UMLAUT, ensure_ascii=False).encode(encoding))
    env = {**ENV, "LC_ALL": "C", "LANG": "C"}
    env.pop("PYTHONUTF8", None)
    env.pop("PYTHONIOENCODING", None)
    proc = subprocess_lesson("trace", str(path), env=env)
    assert proc.returncode == 0, proc.stderr
    assert b"bounce(s)" in proc.stdout and proc.stderr == b""


BINARY = [
    bytes(range(256)),
    b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR",
    os.urandom(4096).replace(b"\xef\xbb\xbf", b"").lstrip(b"\xff\xfe\x00"),
    b"\x7fELF\x02\x01\x01" + b"\x00" * 64,
    json.dumps({**GOOD, "description": "gemäß"}, ensure_ascii=False).encode("latin-1"),
    json.dumps(GOOD).encode("utf-16-le"),  # UTF-16 without a BOM
    b"\xff\xfe" + b"\x00\xd8" + b"{\x00}\x00",  # UTF-16 with a lone surrogate
    b"\xef\xbb\xbf\xc3\x28",
    b'{"objects": \xc0\xaf}',  # overlong UTF-8
]


@pytest.mark.parametrize("data", BINARY, ids=range(len(BINARY)))
def test_binary_junk_is_a_clear_error(data):
    path = write(data)
    assert_one_line_error(*cli_run(path), name=path)


@pytest.mark.parametrize(
    "data, word",
    [
        (b"", "empty"),
        (b"   \n\t ", "empty"),
        (b"\xef\xbb\xbf", "empty"),
        (b"\x00" * 100, "UTF"),
        (b"{", "JSON"),
        (b"{}}", "JSON"),
        (b'{"objects": [], "ray": 1} trailing', "JSON"),
    ],
)
def test_empty_and_truncated(data, word):
    path = write(data)
    assert_one_line_error(*cli_run(path), word, name=path)


# === Valid but hostile JSON === #


def hostile(path, value):
    """GOOD with the field at `path` (a tuple of keys) set to the JSON text `value`."""
    marker = "__HOSTILE__"
    data = json.loads(GOOD_TEXT)
    where = data
    for key in path[:-1]:
        where = where[key]
    where[path[-1]] = marker
    return json.dumps(data).replace(json.dumps(marker), value).encode()


R = ("objects", 0, "r")
P0 = ("ray", "p0")
DIGITS_400 = "9" * 400
HOSTILE = [
    # numbers as strings, booleans, null, containers where a number belongs
    (R, '"1"', "number"),
    (R, "true", "number"),
    (R, "false", "number"),
    (R, "null", "number"),
    (R, "[1]", "number"),
    (R, "{}", "number"),
    (R, '"1e400"', "number"),
    (("objects", 0, "glass"), "true", "number"),
    (("objects", 0, "glass"), '"1.5"', "number"),
    (("objects", 0, "glass"), "false", "number"),
    (P0, '["1", 0, 0]', "number"),
    (P0, "[true, 0, 0]", "number"),
    (P0, '"1, 0, 0"', "three"),
    (P0, "[1, 0]", "three"),
    (P0, "[1, 0, 0, 0]", "three"),
    (P0, "[[1, 0, 0]]", "three"),
    (P0, '{"x": 1, "y": 2, "z": 3}', "three"),
    (P0, "[null, 0, 0]", "number"),
    (("ray", "v0"), "[0, 0, 0]", "zero"),
    (("ray", "v0"), "[0.0, -0.0, 0]", "zero"),
    (("objects", 1, "center"), "[" * 40 + "0" + "]" * 40, "three"),
    (("objects", 1, "center"), "[[0, 0, 0]]", "three"),
    # too large to be a float64
    (R, DIGITS_400, "too large"),
    (R, "-" + DIGITS_400, "too large"),
    (P0, f"[1, {DIGITS_400}, 0]", "too large"),
    (R, "1" * 5000, "too large"),
    (R, "9" * 100_000, "too large"),
    (R, "1e400", "too large"),
    (R, "-1e400", "too large"),
    (P0, "[1e309, 0, 0]", "too large"),
    (R, "1" * 320, "too large"),
    # NaN and Infinity: Python's json takes them, a scene file must not
    (R, "NaN", "NaN"),
    (R, "Infinity", "Infinity"),
    (P0, "[-Infinity, 0, 0]", "Infinity"),
    # type: a list, an object, a number, a wrong case, missing
    (("objects", 0, "type"), '["sphere"]', "type"),
    (("objects", 0, "type"), '{"a": 1}', "type"),
    (("objects", 0, "type"), "1", "type"),
    (("objects", 0, "type"), '"Sphere"', "type"),
    (("objects", 0, "type"), "null", "type"),
    (("objects", 0, "type"), "true", "type"),
    (("objects", 0), "[]", "objects[0]"),
    (("objects", 0), '"sphere"', "objects[0]"),
    (("objects", 0), "null", "objects[0]"),
    (("objects",), '{"type": "sphere"}', "objects"),
    (("objects",), '"many"', "objects"),
    (("ray",), "[[0, 0, 0], [1, 0, 0]]", "ray"),
    (("ray",), '{"p0": [0, 0, 0], "v0": [1, 0, 0], "p1": 1}', "ray"),
    # methods and spawn
    (("methods",), "[]", "methods"),
    (("methods",), '"robust"', "methods"),
    (("methods",), "true", "methods"),
    (("methods",), '{"sphere": ["robust"]}', "methods"),
    (("methods",), '{"sphere": {"a": 1}}', "methods"),
    (("methods",), '{"sphere": 1}', "methods"),
    (("methods",), '{"sphere": "guess"}', "methods"),
    (("methods",), '{"cube": "robust"}', "cube"),
    (("methods",), '{"sphere": null}', "methods"),
    (("spawn",), '["exclude"]', "spawn"),
    (("spawn",), '{"a": 1}', "spawn"),
    (("spawn",), "1", "spawn"),
    (("spawn",), "null", "spawn"),
    (("spawn",), '"jiggle"', "spawn"),
    # max_bounces: float, bool, string, huge, negative
    (("max_bounces",), "10.0", "max_bounces"),
    (("max_bounces",), "1e3", "max_bounces"),
    (("max_bounces",), "true", "max_bounces"),
    (("max_bounces",), '"10"', "max_bounces"),
    (("max_bounces",), "-1", "max_bounces"),
    (("max_bounces",), str(MAX_BOUNCES + 1), str(MAX_BOUNCES)),
    (("max_bounces",), "1" * 30, "max_bounces"),
    (("max_bounces",), "9" * 5000, "max_bounces"),
    (("max_bounces",), "null", "max_bounces"),
    (("max_bounces",), "[]", "max_bounces"),
    (("max_bounces",), "NaN", "NaN"),
    (("max_bounces",), "1e400", "max_bounces"),
    # duplicate keys, a description that is not text
    (("objects", 0), '{"type": "sphere", "center": [0, 0, 0], "r": 1, "r": 2}', "twice"),
    (("description",), "[1, 2]", "description"),
    (("description",), "1", "description"),
]


@pytest.mark.parametrize(
    "path, value, word", HOSTILE, ids=[f"{'.'.join(map(str, p))}={v[:24]}" for p, v, _ in HOSTILE]
)
def test_hostile_json_is_one_line_naming_file_and_field(path, value, word):
    scene = write(hostile(path, value))
    status, out, err = cli_run(scene)
    assert_one_line_error(status, out, err, word, name=scene)
    field = str(path[-1]) if isinstance(path[-1], str) else None
    if field and field not in ("objects", "ray"):
        assert field in err


@pytest.mark.parametrize("depth", [1_000, 100_000, 1_000_000])
def test_deep_nesting(depth):
    for text in (
        "[" * depth + "]" * depth,
        '{"a":' * depth + "1" + "}" * depth,
        hostile(R, "[" * depth + "]" * depth).decode(),
        "[" * depth,
    ):
        path = write(text.encode())
        assert_one_line_error(*cli_run(path), name=path)


def test_many_objects_are_fine():
    spheres = [{"type": "sphere", "center": [3.0 * k, 0, 0], "r": 1} for k in range(3000)]
    data = {"objects": spheres, "ray": {"p0": [1.5, 0.5, 0], "v0": [1, 0, 0]}}
    status, out, err = cli_run(write(json.dumps(data).encode()))
    assert status == 0 and err == "" and out.startswith("1 bounce(s)")


def test_glass_null_is_a_mirror_and_true_is_not_index_1():
    data = json.loads(GOOD_TEXT)
    data["objects"][0]["glass"] = None
    assert cli_run(write(json.dumps(data).encode())) == good_output()
    data["objects"][0]["glass"] = 1
    status, out, _ = cli_run(write(json.dumps(data).encode()))
    assert status == 0
    assert_one_line_error(*cli_run(write(hostile(("objects", 0, "glass"), "true"))), "glass")


def test_load_scene_returns_floats_and_names_the_file(tmp_path):
    path = write(hostile(R, "2"))
    scene, p0, v0, max_bounces = load_scene(path)
    assert p0 == [1.5, 0.5, 0.0] and all(type(x) is float for x in p0 + v0)
    assert scene.objects[0].r == 2.0 and max_bounces == 10
    with pytest.raises(SceneFileError, match=r"objects\[0\]\.r.*number"):
        load_scene(write(hostile(R, '"2"')))


# === Huge inputs === #


def test_file_over_the_limit_is_refused(tmp_path):
    path = tmp_path / "huge.json"
    with open(path, "wb") as f:  # sparse: MAX_BYTES + 1 bytes, almost all of them NUL
        f.write(b"{")
        f.truncate(MAX_BYTES + 1)
    assert_one_line_error(*cli_run(path), "MiB", name=path)


def test_file_at_the_limit_is_read(tmp_path):
    path = tmp_path / "padded.json"
    text = GOOD_TEXT.encode()
    path.write_bytes(text + b" " * (MAX_BYTES - len(text)))
    assert path.stat().st_size == MAX_BYTES
    assert cli_run(path) == good_output()


def test_dev_zero_and_urandom_are_refused_quickly():
    for device in ("/dev/zero", "/dev/urandom"):
        start = time.perf_counter()
        proc = subprocess_lesson("trace", device, timeout=30)
        assert proc.returncode == 2 and b"Traceback" not in proc.stderr
        assert len(proc.stderr.splitlines()) == 1 and device.encode() in proc.stderr
        assert time.perf_counter() - start < 20


def test_dev_null_is_empty():
    assert_one_line_error(*cli_run("/dev/null"), "empty", name="/dev/null")


# === Paths: directories, FIFOs, permissions, odd names, stdin === #


def test_directory(tmp_path):
    assert_one_line_error(*cli_run(tmp_path), "directory", name=tmp_path)


def test_nonexistent(tmp_path):
    path = tmp_path / "nope.json"
    assert_one_line_error(*cli_run(path), "cannot read", name=path)
    assert_one_line_error(*cli_run(tmp_path / "nope"), "cannot read")
    assert_one_line_error(*cli_run(tmp_path / "a-file" / "under.json"), "cannot read")


def test_path_under_a_file():
    path = write(GOOD_TEXT.encode())
    assert_one_line_error(*cli_run(f"{path}/x.json"), "cannot read")


def test_permission_denied(monkeypatch):
    path = write(GOOD_TEXT.encode())
    real_open = os.open

    def deny(p, *args, **kw):
        if os.fspath(p) == str(path):
            raise PermissionError(13, "Permission denied", str(p))
        return real_open(p, *args, **kw)

    monkeypatch.setattr(os, "open", deny)
    assert_one_line_error(*cli_run(path), "permission denied", name=path)


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads every file")
def test_permission_denied_for_real(tmp_path):
    path = write(GOOD_TEXT.encode())
    path.chmod(0)
    assert_one_line_error(*cli_run(path), "permission denied", name=path)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs")
def test_fifo_without_a_writer(tmp_path, monkeypatch):
    monkeypatch.setattr(scenefile, "FIFO_WAIT", 0.2)
    path = tmp_path / "fifo"
    os.mkfifo(path)
    start = time.perf_counter()
    assert_one_line_error(*cli_run(path), "FIFO", name=path)
    assert time.perf_counter() - start < 5


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs")
def test_fifo_with_a_writer(tmp_path):
    path = tmp_path / "fifo"
    os.mkfifo(path)

    def writer():
        with open(path, "wb") as f:
            f.write(GOOD_TEXT.encode())

    thread = threading.Thread(target=writer, daemon=True)
    thread.start()
    got = cli_run(path)
    thread.join(5)
    assert got == good_output()


@pytest.mark.parametrize(
    "name",
    [
        "with space.json",
        "umlaut-äöü.json",
        "quote'\"s.json",
        "-dash.json",
        "new\nline.json",
        "tab\there.json",
        "back\\slash.json",
        "emoji-\U0001f600.json",
    ],
)
def test_odd_file_names(tmp_path, name):
    path = tmp_path / name
    path.write_text(GOOD_TEXT)
    status, out, err = cli_run(path) if not name.startswith("-") else cli_run("--", path)
    assert (status, out, err) == good_output()
    bad = tmp_path / ("bad-" + name)
    bad.write_text("{")
    status, out, err = cli_run(bad)
    assert_one_line_error(status, out, err, "JSON")


def test_undecodable_file_name(tmp_path):
    name = os.fsdecode(b"bad-\xff\xfe.json")
    path = tmp_path / name
    try:
        path.write_text("{")
    except (OSError, UnicodeEncodeError):
        pytest.skip("the file system refuses the name")
    assert_one_line_error(*cli_run(path), "JSON")
    proc = subprocess_lesson("trace", os.fsencode(path))
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1
    assert b"Traceback" not in proc.stderr


@pytest.mark.parametrize("name", ["", "bad\x00name.json", "x" * 5000])
def test_impossible_file_names(name):
    assert_one_line_error(*cli_run(name), "cannot read")


def test_stdin():
    proc = subprocess_lesson("trace", "-", input=GOOD_TEXT.encode("utf-16"))
    assert proc.returncode == 0 and b"bounce(s)" in proc.stdout, proc.stderr
    proc = subprocess_lesson("trace", "-", input=b"\x00junk")
    assert proc.returncode == 2 and proc.stderr.startswith(b"error: <stdin>: ")
    assert len(proc.stderr.splitlines()) == 1
    proc = subprocess_lesson("trace", "-", stdin=subprocess.DEVNULL)
    assert proc.returncode == 2 and b"empty" in proc.stderr


def test_shipped_examples_by_name_only():
    assert cli_run("exercise4")[0] == 0
    assert_one_line_error(*cli_run("../examples/exercise4"), "cannot read")
    assert_one_line_error(*cli_run("exercise99"), "cannot read", name="exercise99")


# === Arguments === #

BAD_OPTIONS = [
    ("--digits", "-1"),
    ("--digits", "18"),
    ("--digits", "1000000000"),
    ("--digits", "9" * 5000),
    ("--digits", "abc"),
    ("--digits", "1e3"),
    ("--digits", "4.5"),
    ("--digits", ""),
    ("--max-bounces", "-1"),
    ("--max-bounces", str(MAX_BOUNCES + 1)),
    ("--max-bounces", "10" + "0" * 100),
    ("--max-bounces", "1.5"),
    ("--max-bounces", "lots"),
    ("--max-bounces", "nan"),
    ("--max-bounces", "inf"),
]


@pytest.mark.parametrize("option, value", BAD_OPTIONS)
def test_bad_options_are_argparse_errors(option, value, capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["trace", "exercise4", option, value])
    assert info.value.code == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "error: argument " + option in err
    assert option.strip("-").replace("-", "_") in err


def test_good_options_at_their_limits():
    status, out, _ = cli_run("exercise4", "--digits", "0")
    assert status == 0 and "(1, 0, 0)" in out
    status, out, _ = cli_run("exercise4", "--digits", str(cli.MAX_DIGITS))
    assert status == 0 and "1.49230769230769" in out
    status, out, _ = cli_run(write(json.dumps(TRAPPED).encode()), "--max-bounces", "0")
    assert status == 0 and out.startswith("0 bounce(s)")


@pytest.mark.parametrize(
    "argv",
    [
        [],
        ["trace"],
        ["frobnicate"],
        ["trace", "a", "b"],
        ["trace", "exercise4", "--colour"],
        ["report", "--rays"],
    ],
)
def test_usage_errors_are_one_line(argv, capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    assert info.value.code == 2
    assert capsys.readouterr().err.count("\n") == 1


# === The trapped ray, Ctrl-C === #


def test_trapped_ray_stops_at_max_bounces():
    status, out, err = cli_run(write(json.dumps(TRAPPED).encode()))
    assert status == 0 and out.startswith("1000 bounce(s)") and err == ""
    status, out, _ = cli_run(write(json.dumps(TRAPPED).encode()), "--json", "--max-bounces", "7")
    data = json.loads(out)
    assert data["bounces"] == 7 and [e["index"] for e in data["events"]] == [1, 0] * 3 + [1]


def test_trapped_ray_beyond_the_limit_is_refused():
    for value in (MAX_BOUNCES + 1, 10**9, 10**100):
        data = {**TRAPPED, "max_bounces": value}
        assert_one_line_error(*cli_run(write(json.dumps(data).encode())), str(MAX_BOUNCES))


def test_ctrl_c_is_one_line_and_status_130(tmp_path):
    path = tmp_path / "trapped.json"
    # Far triangles that are never hit but tested at every bounce: slow enough
    # in every backend's one-ray path to be interrupted.
    far = [
        {"type": "triangle", "q1": [50 + k, 0, 0], "q2": [51 + k, 0, 0], "q3": [50 + k, 1, 0]}
        for k in range(400)
    ]
    trapped = {**TRAPPED, "objects": TRAPPED["objects"] + far, "max_bounces": MAX_BOUNCES}
    path.write_text(json.dumps(trapped))
    code = (
        "import sys, lesson.cli\n"
        "sys.stderr.write('ready\\n'); sys.stderr.flush()\n"
        f"raise SystemExit(lesson.cli.main(['trace', {str(path)!r}]))\n"
    )
    # The numpy backend: a signal waits for compiled code to return. SIGINT as a
    # terminal has it: a CI job started in the background (`cmd &` in a script)
    # inherits it ignored, and Python then leaves it so.
    env = {**ENV, "LESSON_BACKEND": "numpy"}
    proc = subprocess.Popen(
        [sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    assert proc.stderr.readline() == b"ready\n"
    time.sleep(0.7)  # well inside the trace (over a minute at the limit)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert err == b"interrupted\n" and out == b""


# === Output: a reader that goes away, strict JSON === #


@pytest.mark.parametrize("extra", [[], ["--json"]])
def test_broken_pipe_is_a_quiet_exit(tmp_path, extra):
    path = tmp_path / "trapped.json"
    path.write_text(json.dumps({**TRAPPED, "max_bounces": 3000}))  # 200 kB > a pipe
    proc = subprocess.Popen(
        [sys.executable, "-m", "lesson", "trace", str(path), *extra],
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    first = proc.stdout.readline()
    assert first
    proc.stdout.close()
    err = proc.stderr.read()
    proc.wait(timeout=30)
    assert err == b"", err
    assert proc.returncode == 141


def _strict(text):
    def refuse(token):
        raise ValueError(token)

    return json.loads(text, parse_constant=refuse)


@pytest.mark.parametrize("scene", ["exercise4", "exercise6", "trapped", "far", "glass"])
def test_json_output_is_strict(scene):
    if scene == "trapped":
        scene = write(json.dumps(TRAPPED).encode())
    elif scene == "far":
        scene = write(
            json.dumps(
                {
                    "objects": [
                        {"type": "sphere", "center": [1e150, 0, 0], "r": 1e149},
                        {"type": "plane", "point": [0, 0, -1e300], "normal": [0, 0, 1]},
                    ],
                    "ray": {"p0": [0, 0, 0], "v0": [1, 1e-300, -1e-300]},
                }
            ).encode()
        )
    elif scene == "glass":
        scene = write(
            json.dumps(
                {
                    "objects": [
                        {"type": "sphere", "center": [0, 0, 0], "r": 1, "glass": 1.5},
                        {"type": "triangle", "q1": [-5, -5, 5], "q2": [5, -5, 5], "q3": [0, 5, 5]},
                    ],
                    "ray": {"p0": [0.3, 0.1, -4], "v0": [0, 0, 1]},
                }
            ).encode()
        )
    status, out, err = cli_run(scene, "--json")
    assert status == 0, err
    data = _strict(out)
    assert data["bounces"] == len(data["events"])


def test_overflowing_trace_is_an_error_not_bad_json():
    scene = write(
        json.dumps(
            {
                "objects": [
                    {"type": "plane", "point": [0, 0, 1.7e308], "normal": [0, 1e-300, 1]},
                    {"type": "plane", "point": [0, 0, -1.7e308], "normal": [0, 0, 1]},
                ],
                "ray": {"p0": [1.7e308, -1.7e308, 0], "v0": [-1, 1, 1]},
            }
        ).encode()
    )
    status, out, err = cli_run(scene, "--json")
    if status == 0:
        _strict(out)
    else:
        assert_one_line_error(status, out, err, name=scene)


# === A bug is one line that says so === #


def test_an_internal_error_is_one_line_that_says_bug(monkeypatch):
    from lesson.tracer.scene import Scene

    def broken(self, *a, **kw):
        raise ZeroDivisionError("oops")

    monkeypatch.setattr(Scene, "trace", broken)
    path = write(GOOD_TEXT.encode())
    status, out, err = cli_run(path)
    assert_one_line_error(status, out, err, "bug", "ZeroDivisionError", name=path)
    monkeypatch.setenv("LESSON_DEBUG", "1")
    with pytest.raises(ZeroDivisionError):
        cli.main(["trace", str(path)])


# === python -m lesson report: checks before the run === #


@pytest.fixture
def no_build(monkeypatch):
    def build(*a, **kw):
        raise AssertionError("the report ran before its arguments were checked")

    monkeypatch.setattr(report, "build", build)


def report_main(*args):
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            status = cli.main(["report", *map(str, args)])
        except SystemExit as e:
            status = e.code
    return status, err.getvalue()


@pytest.mark.parametrize(
    "rays", ["0", "-1", "-1000", "1", "9", "99", "abc", "1e6", "1.5", str(10**12), "9" * 5000, ""]
)
def test_report_bad_rays(rays, no_build):
    status, err = report_main("--quick", "--rays", rays)
    assert status == 2 and err.count("\n") == 1 and "rays" in err


def test_report_out_checked_before_the_run(tmp_path, no_build):
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "report.md").mkdir()
    for out, word in [
        (a_file, "not a directory"),
        (a_file / "sub", "is a file"),
        (a_file / "sub" / "deeper", "is a file"),
        ("", "empty"),
        ("/proc/lesson-cannot-be-here", "cannot"),
        (tmp_path / "taken", "report.md"),
        ("bad\x00name", "out"),
    ]:
        start = time.perf_counter()
        status, err = report_main("--quick", "--out", out)
        assert status == 2 and err.count("\n") == 1 and "--out" in err and word in err, err
        assert "Traceback" not in err
        assert time.perf_counter() - start < 1


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes everywhere")
def test_report_out_unwritable(tmp_path, no_build):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    status, err = report_main("--quick", "--out", locked / "sub")
    assert status == 2 and err.count("\n") == 1 and "--out" in err


def test_report_without_mpmath_in_process(monkeypatch, no_build):
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "mpmath" else real(name, *a)
    )
    status, err = report_main("--quick")
    assert status == 2
    assert err == 'error: the report needs mpmath: pip install "lesson[report]"\n'


BLOCK = """
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {blocked!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
sys.meta_path.insert(0, Block())
import runpy
sys.argv = ["lesson"] + {argv!r}
runpy.run_module("lesson", run_name="__main__", alter_sys=True)
"""


def test_report_without_mpmath_in_a_fresh_process():
    code = BLOCK.format(blocked={"mpmath"}, argv=["report", "--quick"])
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", code], env=ENV, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 2
    assert proc.stderr == 'error: the report needs mpmath: pip install "lesson[report]"\n'
    assert proc.stdout == ""
    assert time.perf_counter() - start < 20


def test_report_without_matplotlib_skips_the_plot(tmp_path, monkeypatch):
    monkeypatch.setattr(
        report,
        "build",
        lambda **kw: {"fake": True, "err": float("nan"), "cond": [float("inf"), -float("inf")]},
    )
    monkeypatch.setattr(tables, "render", lambda results: "# the report")
    monkeypatch.setattr(tables, "plot", lambda *a: pytest.fail("plotted without matplotlib"))
    real = cli._have
    monkeypatch.setattr(cli, "_have", lambda m: False if m == "matplotlib" else real(m))
    status, err = report_main("--out", tmp_path / "out")
    assert status == 0
    assert (tmp_path / "out" / "report.md").read_text() == "# the report\n"
    # strict JSON: no NaN / Infinity tokens
    assert _strict((tmp_path / "out" / "results.json").read_text()) == {
        "fake": True,
        "err": "nan",
        "cond": ["inf", "-inf"],
    }
    assert not (tmp_path / "out" / "error_vs_time.png").exists()
    assert 'pip install "lesson[plot]"' in err and "Traceback" not in err


def test_readme_and_docstring_say_the_same_about_mpmath():
    line = 'error: the report needs mpmath: pip install "lesson[report]"'
    assert line == "error: " + cli.NEEDS_MPMATH
    assert line in cli.__doc__
    assert line in (ROOT / "README.md").read_text()
    assert 'report = ["mpmath' in (ROOT / "pyproject.toml").read_text()


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
@pytest.mark.parametrize("extra", [[], ["--json"]])
def test_full_disk_is_one_line(extra):
    with open("/dev/full", "wb") as full:
        proc = subprocess.run(
            [sys.executable, "-m", "lesson", "trace", "exercise4", *extra],
            env=ENV,
            stdout=full,
            stderr=subprocess.PIPE,
            timeout=60,
        )
    assert proc.returncode == 2
    assert proc.stderr == b"error: cannot write the output (No space left on device)\n"


def test_head_dash_1_in_a_shell(tmp_path):
    path = tmp_path / "trapped.json"
    path.write_text(json.dumps({**TRAPPED, "max_bounces": 3000}))
    command = f"{sys.executable} -m lesson trace '{path}' | head -1"
    proc = subprocess.run(["sh", "-c", command], env=ENV, capture_output=True, timeout=60)
    assert proc.stdout == b"3000 bounce(s); object k is the k-th in the file\n"
    assert proc.stderr == b""


def test_zero_bounces_json_is_valid():
    status, out, _ = cli_run("exercise4", "--json", "--max-bounces", "0")
    assert status == 0 and _strict(out)["events"] == [] and _strict(out)["bounces"] == 0
