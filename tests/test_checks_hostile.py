"""The self-checks against student code that does anything: never returns, exits,
raises BaseExceptions, returns answers that break whatever reads them.

Every check must answer (a Feedback, quickly) and leave the process usable;
only the user's KeyboardInterrupt stops a check.
"""

import signal
import sys
import threading
import time
import tracemalloc

import numpy as np
import pytest

import lesson
from lesson.course import checks

LIMIT = 0.3  # seconds: short, so the suite stays fast

ALL_CHECKS = (
    checks.check_plane,
    checks.check_reflect,
    checks.check_sphere,
    checks.check_triangle,
    checks.check_bounces,
    checks.check_refract,
    checks.check_schlick,
    checks.check_aim,
)


def right_reflect(v0, n):
    return lesson.reflect(v0, n)


def assert_usable_afterwards():
    """A normal check still passes, and SIGALRM and the tracer are as they were."""
    assert checks.check_reflect(right_reflect).status == "correct"
    assert sys.gettrace() is None or "coverage" in type(sys.gettrace()).__module__
    if hasattr(signal, "SIGALRM"):
        assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


# === Functions that do not return === #


def endless(*args):
    while True:
        pass


def long_sleep(*args):
    time.sleep(60)


def swallows_everything(*args):
    while True:
        try:
            time.sleep(0.01)
        except BaseException:
            pass


def swallows_while_computing(*args):
    n = 0
    while True:
        try:
            n += 1
        except BaseException:
            pass


def swallows_then_answers(v0, n):
    try:
        while True:
            pass
    except BaseException:
        return lesson.reflect(v0, n)  # right, but only after the time is up


def endless_in_a_helper(*args):
    def helper():
        while True:
            sum(range(100))

    return helper()


@pytest.mark.parametrize(
    "fn",
    [
        endless,
        long_sleep,
        swallows_everything,
        swallows_while_computing,
        swallows_then_answers,
        endless_in_a_helper,
    ],
)
def test_a_function_that_does_not_return_is_stopped(fn):
    started = time.monotonic()
    feedback = checks.check_reflect(fn, time_limit=LIMIT)
    assert time.monotonic() - started < 3
    assert feedback.status == "not yet"
    assert f"did not return within {LIMIT} s on case 1" in feedback.message
    assert "input:" in feedback.message and "v0 = (" in feedback.message
    assert_usable_afterwards()


def test_the_timeout_names_the_case_it_happened_on():
    def slow_when_grazing(v0, n):
        if v0 @ n == 0:
            time.sleep(30)
        return lesson.reflect(v0, n)

    feedback = checks.check_reflect(slow_when_grazing, time_limit=LIMIT)
    assert feedback.status == "not yet" and feedback.case == "grazing"
    assert f"within {LIMIT} s on case 5" in feedback.message
    assert "case 5 of 5" in feedback.message


@pytest.mark.parametrize("check", ALL_CHECKS)
def test_every_check_has_a_time_limit(check):
    feedback = check(endless, time_limit=LIMIT)
    assert feedback.status == "not yet", check.__name__
    assert "did not return within" in feedback.message
    assert_usable_afterwards()


def test_the_module_default_time_limit(monkeypatch):
    monkeypatch.setattr(checks, "TIME_LIMIT", 0.2)
    feedback = checks.check_schlick(long_sleep)
    assert "did not return within 0.2 s" in feedback.message


def test_a_bad_time_limit_is_refused():
    for bad in (0, -1, "5", True):
        with pytest.raises(ValueError):
            checks.check_reflect(right_reflect, time_limit=bad)


def naps(*args):
    while True:
        time.sleep(0.01)


def test_the_time_limit_outside_the_main_thread():
    box = []
    worker = threading.Thread(
        target=lambda: box.append(
            (
                checks.check_reflect(naps, time_limit=LIMIT),
                checks.check_reflect(right_reflect, time_limit=LIMIT),
            )
        )
    )
    worker.start()
    worker.join(10)
    assert box, "the check in a thread did not answer"
    timed_out, right = box[0]
    assert "did not return within" in timed_out.message
    assert right.status == "correct"


def test_an_earlier_timer_is_left_running():
    fired = []
    previous = signal.signal(signal.SIGALRM, lambda *a: fired.append(1))
    try:
        signal.setitimer(signal.ITIMER_REAL, 30)
        checks.check_reflect(endless, time_limit=LIMIT)
        left, _ = signal.getitimer(signal.ITIMER_REAL)
        assert 25 < left < 30
        assert signal.getsignal(signal.SIGALRM) is not checks._Alarm
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    assert not fired


def test_time_up_is_never_raised_where_python_would_swallow_it():
    # The garbage collector runs weak references' callbacks (a WeakValueDictionary's
    # `remove`) wherever the student's code is: _TimeUp raised there would only be
    # printed ("Exception ignored in ..."), and the student's loop would go on.
    import weakref

    from lesson.course import sandbox

    alarm = sandbox._Alarm(1.0)
    alarm.active = True
    in_weakref = eval("__import__('sys')._getframe()", vars(weakref))
    assert alarm.trace(in_weakref, "line", None) is None
    with pytest.raises(sandbox._TimeUp):
        alarm.trace(sys._getframe(), "line", None)

    class Value:
        pass

    def churn():  # every assignment frees the last value: its callback runs
        d = weakref.WeakValueDictionary()
        while True:
            d[0] = Value()

    unraisable = []
    previous, sys.unraisablehook = sys.unraisablehook, unraisable.append
    try:
        outcome = sandbox.attempt(churn, 0.3)
    finally:
        sys.unraisablehook = previous
    assert outcome.timed_out and not unraisable


# === Exits and other BaseExceptions === #


class Custom(BaseException):
    pass


@pytest.mark.parametrize(
    "exc, name",
    [
        (lambda: sys.exit(), "SystemExit"),
        (lambda: sys.exit(3), "SystemExit"),
        (lambda: (_ for _ in ()).throw(SystemExit("bye")), "SystemExit"),
        (lambda: (_ for _ in ()).throw(GeneratorExit()), "GeneratorExit"),
        (lambda: (_ for _ in ()).throw(BaseException("base")), "BaseException"),
        (lambda: (_ for _ in ()).throw(Custom("mine")), "Custom"),
    ],
)
def test_base_exceptions_become_feedback(exc, name):
    for check in ALL_CHECKS:
        feedback = check(lambda *args: exc())
        assert feedback.status == "not yet", check.__name__
        assert f"raised {name}" in feedback.message and "on case 1" in feedback.message
        assert "input:" in feedback.message
    assert_usable_afterwards()


def test_keyboard_interrupt_stops_the_check_and_names_the_case():
    def interrupted_on_the_third(v0, n, calls=[]):  # noqa: B006 (counts the calls)
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return lesson.reflect(v0, n)

    with pytest.raises(KeyboardInterrupt) as info:
        checks.check_reflect(interrupted_on_the_third)
    assert "case 3 of 5" in str(info.value) and "normal turned round" in str(info.value)
    assert "reflect_dir" in str(info.value)
    assert_usable_afterwards()


def test_keyboard_interrupt_from_a_signal_during_a_sleep():
    def sleepy(v0, n):
        signal.raise_signal(signal.SIGINT)  # the stop button
        time.sleep(10)

    # Python's own SIGINT handler, as a notebook's kernel has it (a CI job started
    # in the background, `cmd &` in a script, inherits SIGINT ignored).
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt, match="case 1 of 5"):
            checks.check_reflect(sleepy)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert_usable_afterwards()


# === Answers that break whatever reads them === #


class BadRepr:
    def __repr__(self):
        raise RuntimeError("no repr")

    __str__ = __repr__


class EndlessRepr:
    def __repr__(self):
        while True:
            pass


class BadIter:
    def __iter__(self):
        raise RuntimeError("no items")

    def __len__(self):
        return 3


class ExitingArray:
    def __array__(self, *args, **kwargs):
        raise SystemExit("from __array__")

    def __len__(self):
        raise SystemExit("from __len__")


class EndlessItems:
    def __len__(self):
        return 3

    def __getitem__(self, k):
        while True:
            pass


class BadStr(Exception):
    def __str__(self):
        raise RuntimeError("no str")


@pytest.mark.parametrize(
    "answer",
    [
        BadRepr(),
        EndlessRepr(),
        BadIter(),
        ExitingArray(),
        EndlessItems(),
        [BadRepr(), 0, 0],
        np.array([BadRepr(), 0, 0], dtype=object),
        np.array([EndlessRepr(), 1, 2], dtype=object),
    ],
)
def test_answers_whose_repr_or_iteration_fail_are_not_yet(answer):
    for check in (
        checks.check_plane,
        checks.check_reflect,
        checks.check_bounces,
        checks.check_refract,
        checks.check_schlick,
        checks.check_aim,
    ):
        started = time.monotonic()
        feedback = check(lambda *args: answer, time_limit=LIMIT)
        assert feedback.status == "not yet", (check.__name__, feedback.message)
        assert time.monotonic() - started < 4 * LIMIT + 1
    assert_usable_afterwards()


def test_an_exception_whose_str_fails():
    def raising(v0, n):
        raise BadStr

    feedback = checks.check_reflect(raising)
    assert feedback.status == "not yet" and "raised BadStr on case 1" in feedback.message


def test_show_never_raises():
    for x in (
        BadRepr(),
        ExitingArray(),
        [BadRepr()],
        "x" * 10**6,
        list(range(10**5)),
        np.zeros(10**5),
        {1: BadRepr()},
        (x for x in range(3)),
        1 + 1j,
    ):
        text = checks._show(x)
        assert isinstance(text, str) and len(text) <= 120


# === Complex numbers are never right === #


def plus_j(f, j=5j):
    """f's answer with j added to its numbers, in the shape f gives them."""

    def g(*args):
        got = f(*args)
        if got is None:
            return None
        if hasattr(got, "point"):
            got = (got.t, got.point, got.direction)
        if isinstance(got, tuple):
            return (got[0] + j, got[1] + j, got[2] + j)
        return got + j

    return g


def snell_dir(v0, n, eta):
    v1, tir = lesson.refraction.snell(v0, n, eta)
    return None if tir else v1


def aim(scene, p0):
    from lesson.course.widgets import search_aim

    return np.array([*search_aim(scene, p0)[:2], -1.0])


@pytest.mark.parametrize(
    "check, right",
    [
        (checks.check_plane, lesson.intersect_plane),
        (checks.check_sphere, lesson.intersect_sphere),
        (checks.check_triangle, lesson.intersect_triangle),
        (checks.check_reflect, right_reflect),
        (checks.check_refract, snell_dir),
        (checks.check_schlick, lesson.schlick),
        (checks.check_aim, aim),
    ],
)
@pytest.mark.parametrize("j", [5j, 0j])
def test_complex_answers_are_not_yet(check, right, j):
    assert check(right).status == "correct"
    feedback = check(plus_j(right, j))
    assert feedback.status == "not yet", (check.__name__, feedback.message)
    assert "real numbers" in feedback.message


@pytest.mark.parametrize(
    "answer", [[1 + 0j, 0, 0], (np.complex128(1), 0.0, 0.0), np.array([1, 0, 0], dtype=object) + 1j]
)
def test_complex_inside_a_list(answer):
    feedback = checks.check_reflect(lambda v0, n: answer)
    assert feedback.status == "not yet" and "real numbers" in feedback.message


def test_true_is_not_a_number():
    assert checks.check_schlick(lambda cos_i, n1, n2: True).status == "not yet"
    assert checks.check_reflect(lambda v0, n: [True, False, False]).status == "not yet"
    assert checks.check_bounces(lambda triangles, p0, v0: [True, 2]).status == "not yet"


# === Bounce sequences: lists, not text or generators === #


def endless_generator(*args):
    k = 0
    while True:
        k += 1
        yield k % 2 + 1


@pytest.mark.parametrize(
    "answer, words",
    [
        ("12", "not a str"),
        (b"\x01\x02", "not a bytes"),
        ({1: 2}, "not a dict"),
        ({1, 2}, "not a set"),
        (iter([1, 2]), "not a list_iterator"),
        (map(int, "12"), "not a map"),
        (range(1, 3), "return a list of triangle numbers"),
    ],
)
def test_bounces_refuse_what_is_not_a_list(answer, words):
    feedback = checks.check_bounces(lambda triangles, p0, v0: answer)
    assert feedback.status == "not yet" and words in feedback.message


def test_an_endless_generator_as_bounces_is_not_read():
    tracemalloc.start()
    try:
        started = time.monotonic()
        feedback = checks.check_bounces(endless_generator)
        elapsed = time.monotonic() - started
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert feedback.status == "not yet" and "return a list such as [1, 2]" in feedback.message
    assert elapsed < 2 and peak < 50e6


def test_a_huge_list_as_bounces_is_read_only_as_far_as_needed():
    feedback = checks.check_bounces(lambda triangles, p0, v0: [1, 2] * 10**6)
    assert feedback.status == "not yet" and len(feedback.message) < 2000


def test_bounces_accept_tuples_and_integer_arrays():
    from lesson.tracer.scene import Scene
    from lesson.tracer.surfaces import Triangle

    def right(triangles, p0, v0):
        path = Scene([Triangle(*q) for q in triangles]).trace(p0, v0)
        return [int(h) + 1 for h in path.hits]

    assert checks.check_bounces(right).status == "correct"
    assert checks.check_bounces(lambda *a: tuple(right(*a))).status == "correct"
    assert checks.check_bounces(lambda *a: np.array(right(*a), dtype=int)).status == "correct"


# === NotImplementedError: the stub, or not === #


def test_not_implemented_later_or_from_a_helper_is_not_yet():
    def todo_branch(v0, n):
        if v0 @ n == 0:
            raise NotImplementedError("TODO: the grazing ray")
        return lesson.reflect(v0, n)

    def helper(v0):
        raise NotImplementedError("your code here")

    def calls_a_stub(v0, n):
        return helper(v0)

    def after_some_work(v0, n):
        c = v0 @ n  # noqa: F841 (some work before the raise)
        raise NotImplementedError("your code here")

    later = checks.check_reflect(todo_branch)
    assert later.status == "not yet" and later.case == "grazing"
    assert "raised NotImplementedError on case 5: TODO: the grazing ray" in later.message
    for fn in (calls_a_stub, after_some_work):
        feedback = checks.check_reflect(fn)
        assert feedback.status == "not yet" and "NotImplementedError on case 1" in feedback.message


def test_the_untouched_stub_in_its_forms():
    def with_docstring(v0, n):
        """v0 mirrored."""
        # YOUR CODE HERE
        raise NotImplementedError("your code here")

    def bare(v0, n):
        raise NotImplementedError

    class Stub:
        def __call__(self, v0, n):
            raise NotImplementedError()

    for stub in (with_docstring, bare, Stub()):
        assert checks.check_reflect(stub).status == "not answered yet"


@pytest.mark.parametrize("check", ALL_CHECKS)
def test_none_is_not_answered_yet(check):
    feedback = check(None)
    assert feedback.status == "not answered yet" and feedback.message.startswith("not answered")


@pytest.mark.parametrize("answer", [3.0, "hit_plane", [lesson.intersect_plane]])
def test_not_a_function(answer):
    feedback = checks.check_plane(answer)
    assert feedback.status == "not yet" and "should be a function" in feedback.message


# === The calling convention === #


def test_parameters_named_differently_or_positional_only():
    def renamed(direction, normal):
        return lesson.reflect(direction, normal)

    def positional_only(a, b, /):
        return lesson.reflect(a, b)

    def with_extra_defaults(a, b, c=1, *rest, scale=1.0):
        return lesson.reflect(a, b) * scale

    for fn in (renamed, positional_only, with_extra_defaults, lambda *args: lesson.reflect(*args)):
        assert checks.check_reflect(fn).status == "correct"
    assert (
        checks.check_plane(lambda a, b, c, /: lesson.intersect_plane(a, b, c)).status == "correct"
    )


@pytest.mark.parametrize(
    "fn, says",
    [
        (lambda v0: v0, "reflect_dir should take (v0, n)"),
        (lambda v0, n, eta: v0, "reflect_dir should take (v0, n)"),
        (lambda *, v0, n: v0, "reflect_dir should take (v0, n)"),
    ],
)
def test_a_wrong_signature_is_named(fn, says):
    feedback = checks.check_reflect(fn)
    assert feedback.status == "not yet" and says in feedback.message
    assert "yours takes (" in feedback.message


def test_student_output_is_fine(capsys):
    def chatty(v0, n):
        print("computing", v0)
        return lesson.reflect(v0, n)

    assert checks.check_reflect(chatty).status == "correct"
    assert "computing" in capsys.readouterr().out


# === In a real Jupyter kernel === #


def test_an_endless_loop_in_a_jupyter_kernel():
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    from pathlib import Path

    root = Path(checks.__file__).resolve().parent.parent
    nb = nbformat.v4.new_notebook(
        cells=[
            nbformat.v4.new_code_cell(
                f"import sys; sys.path.insert(0, {str(root)!r})\n"
                "from lesson.course import checks\n"
                "def reflect_dir(v0, n):\n"
                "    while True:\n"
                "        try:\n"
                "            pass\n"
                "        except BaseException:\n"
                "            pass\n"
                "checks.check_reflect(reflect_dir, time_limit=0.5)"
            ),
            nbformat.v4.new_code_cell(
                "import lesson\nchecks.check_reflect(lambda v0, n: lesson.reflect(v0, n))"
            ),
        ]
    )
    nbclient.NotebookClient(nb, timeout=60, kernel_name="python3").execute()
    first = nb.cells[0].outputs[0]["data"]["text/plain"]
    second = nb.cells[1].outputs[0]["data"]["text/plain"]
    assert "did not return within 0.5 s on case 1" in first
    assert second.startswith("correct:")
