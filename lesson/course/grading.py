"""Grading a student's function: run it on cases, compare, and say how it did, as a `Feedback`.

`run_cases(name, fn, cases, compare, ...)` checks the signature, runs `fn` on
each `Case` under the time limit (`lesson.course.sandbox`), hands the answer
to `compare`, which raises `_Wrong` with what is wrong, and turns the first
failure, or the untouched stub, into the feedback. `lesson.course.checks`
holds the exercises' cases and documents what the student sees.

>>> cases = [Case("one", {"x": 1.0}, 2.0, "double it")]
>>> def compare(got, case):
...     if got != case.expected:
...         raise _Wrong(f"got {_show(got)}")
>>> run_cases("double", lambda x: 2 * x, cases, compare, time_limit=1).status
'correct'
>>> print(run_cases("double", lambda x: x, cases, compare, time_limit=1))
not yet: case 1 of 1 (one)
  input:    x = 1
  expected: 2
  problem:  got 1
  hint:     double it
"""

import copy
import dis
import functools
import inspect
import reprlib
from collections.abc import Iterator, Mapping, Set
from dataclasses import dataclass, field

import numpy as np

from ..numbers import fmt
from .sandbox import STOPS, attempt, quietly

CORRECT, NOT_YET, NOT_ANSWERED = "correct", "not yet", "not answered yet"


@dataclass(frozen=True)
class Feedback:
    """What a check found: `status` (correct / not yet / not answered yet) and the `message`."""

    status: str
    message: str
    case: str | None = None

    def __repr__(self):
        return self.message

    def __bool__(self):
        return self.status == CORRECT


@dataclass(frozen=True)
class Case:
    """One input, its expected result, and the hint to give when the answer differs."""

    label: str
    args: dict
    expected: object
    hint: str
    hard: bool = False
    reveal: bool = True
    extra: dict = field(default_factory=dict)


class _Wrong(Exception):
    """Raised by a comparison: the answer is wrong, with a description of how."""


# === Showing inputs and results in the messages === #


def _num(x):
    return fmt(x, 6, "short")


_REPR = reprlib.Repr()
_REPR.maxstring, _REPR.maxother, _REPR.maxlist, _REPR.maxtuple = 60, 120, 8, 8


def _show(x):
    """A short, stable text form of an input or a result; never raises, whatever x is.

    >>> _show([1, 2.5]), _show(1 + 2j), _show(True)
    ('(1, 2.5)', '(1+2j)', 'True')
    """
    try:
        return _short(_show_unguarded(x))
    except STOPS:
        raise
    except BaseException:
        return f"a {type(x).__name__} that cannot be shown"


def _show_unguarded(x):
    if x is None:
        return "None"
    if isinstance(x, (bool, np.bool_)):
        return str(bool(x))
    if isinstance(x, (int, float, np.integer, np.floating)):
        return _num(x)
    if isinstance(x, (complex, np.complexfloating)):
        return repr(complex(x))
    if isinstance(x, (str, bytes, bytearray, Mapping, Set, Iterator)):
        return _REPR.repr(x)
    if hasattr(x, "objects") and hasattr(x, "trace"):
        return f"a Scene of {len(x.objects)} objects"
    try:
        a = np.asarray(x)
    except Exception:
        a = None
    if a is not None and a.dtype.kind in "iufc":
        if a.ndim == 1 and a.size <= 6:
            return "(" + ", ".join(_show(v) for v in a) + ")"
        if a.ndim >= 2 and a.shape[-1] == 3 and a.size <= 24:
            return "[" + ", ".join(_show(r) for r in a) + "]"
    return _REPR.repr(x)


def _short(s, n=120):
    return s if len(s) <= n else s[: n - 3] + "..."


def _show_args(args):
    return ", ".join(f"{k} = {_show(v)}" for k, v in args.items())


def _limit(time_limit):
    seconds = time_limit
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not seconds > 0:
        raise ValueError(f"time_limit should be a number of seconds > 0, got {seconds!r}")
    return float(seconds)


def _raised(e):
    text = str(e)
    return type(e).__name__ + (f": {_short(text, 200)}" if text else "")


# === The student's function: its signature, and the untouched stub === #


def _signature_problem(name, fn, params):
    """A message if fn cannot be called with len(params) positional arguments, else None."""
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):  # a builtin, or no signature to read: just call it
        return None
    try:
        sig.bind(*params)
    except TypeError:
        return (
            f"not yet: {name} should take ({', '.join(params)}), in that order; "
            f"yours takes {_short(str(sig))}."
        )
    return None


def _code(fn):
    """The code object of fn's own body (through decorators and partials), or None."""
    for _ in range(10):
        fn = inspect.unwrap(fn)
        if isinstance(fn, functools.partial):
            fn = fn.func
        elif inspect.ismethod(fn):
            fn = fn.__func__
        else:
            break
    code = getattr(fn, "__code__", None)
    if code is None and not inspect.isroutine(fn):
        code = getattr(getattr(type(fn), "__call__", None), "__code__", None)  # noqa: B004 (its code)
    return code if inspect.iscode(code) else None


_STUB_OPS = {
    "RESUME",
    "NOP",
    "CACHE",
    "EXTENDED_ARG",
    "COPY_FREE_VARS",
    "MAKE_CELL",
    "LOAD_GLOBAL",
    "LOAD_NAME",
    "LOAD_CONST",
    "PUSH_NULL",
    "PRECALL",
    "CALL",
    "CALL_FUNCTION",
    "KW_NAMES",
    "RAISE_VARARGS",
}


def _only_raises(code):
    """Whether the body of `code` is just `raise NotImplementedError(...)`.

    >>> def stub(p0, v0, n):
    ...     "A docstring."
    ...     raise NotImplementedError("your code here")
    >>> def started(p0, v0, n):
    ...     t = 1
    ...     raise NotImplementedError("your code here")
    >>> _only_raises(stub.__code__), _only_raises(started.__code__)
    (True, False)
    """
    for ins in dis.get_instructions(code):
        if ins.opname == "RAISE_VARARGS":
            return True
        if ins.opname not in _STUB_OPS or (
            ins.opname in ("LOAD_GLOBAL", "LOAD_NAME") and ins.argval != "NotImplementedError"
        ):
            return False
    return False


def _is_stub(code, error):
    """Whether `error` is the untouched stub's NotImplementedError, raised by its own body."""
    if not isinstance(error, NotImplementedError) or code is None:
        return False
    tb = error.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    return tb is not None and tb.tb_frame.f_code is code and _only_raises(code)


def _inspect(name, fn, params):
    """(signature problem or None, fn's code or None)."""
    return _signature_problem(name, fn, params), _code(fn)


# === Running the cases === #


def run_cases(name, fn, cases, compare, show_expected=_show, *, time_limit):
    """Run `fn` on every case; the first failure (or the stub) decides the feedback.

    `fn` is called positionally, in the order of the case's args, on copies of
    them; each call, and the reading of its answer, gets `time_limit` seconds
    (`lesson.course.checks.TIME_LIMIT` when a check is given none).
    """
    seconds = _limit(time_limit)
    if fn is None:
        return _not_answered(name)
    if not callable(fn):
        shown = quietly(lambda: _show(fn), f"a {type(fn).__name__}", seconds)
        return Feedback(NOT_YET, f"not yet: {name} should be a function, got {shown}.")
    params = list(cases[0].args)
    problem, code = quietly(lambda: _inspect(name, fn, params), (None, None), seconds)
    if problem:
        return Feedback(NOT_YET, problem)
    for k, case in enumerate(cases, 1):
        where = f"case {k} of {len(cases)} ({case.label}{', a hard case' if case.hard else ''})"
        try:
            feedback = _run_case(name, fn, code, case, k, where, compare, show_expected, seconds)
        except KeyboardInterrupt:
            raise KeyboardInterrupt(
                f"the check of {name} was stopped during {where}; input: {_show_args(case.args)}"
            ) from None
        if feedback is not None:
            return feedback
    n_hard = sum(c.hard for c in cases)
    return Feedback(
        CORRECT,
        f"correct: {name} passes all {len(cases)} cases "
        f"({len(cases) - n_hard} ordinary, {n_hard} hard).",
    )


def _run_case(name, fn, code, case, k, where, compare, show_expected, seconds):
    """None if fn passes the case, else the Feedback."""
    args = [copy.deepcopy(v) for v in case.args.values()]  # the student may change them
    called = attempt(lambda: fn(*args), seconds)
    if isinstance(called.error, KeyboardInterrupt):
        raise called.error
    if called.timed_out:
        problem = (
            f"your {name} did not return within {_num(seconds)} s on case {k}: "
            "a loop that never ends, or a long sleep?"
        )
    elif called.error is not None:
        if k == 1 and _is_stub(code, called.error):
            return _not_answered(name)
        error = called.error
        detail = quietly(lambda: _short(str(error), 200), "", seconds)
        problem = f"your {name} raised {type(error).__name__} on case {k}" + (
            f": {detail}" if detail else ""
        )
    else:
        got = called.value
        checked = attempt(lambda: compare(got, case), seconds)
        if checked.error is None and not checked.timed_out:
            return None
        if isinstance(checked.error, KeyboardInterrupt):
            raise checked.error
        if isinstance(checked.error, _Wrong):
            problem = str(checked.error)
        else:  # an answer of a kind the comparison cannot even read, or that takes for ever
            why = (
                f"reading it took more than {_num(seconds)} s"
                if checked.timed_out
                else quietly(lambda: _raised(checked.error), type(checked.error).__name__, seconds)
            )
            shown = quietly(lambda: _show(got), f"a {type(got).__name__}", seconds)
            problem = f"could not read the answer {shown} ({why})"
    return _not_yet(where, case, problem, show_expected)


def _not_answered(name):
    return Feedback(
        NOT_ANSWERED,
        f"not answered yet: {name} is still the stub. Write it, "
        "run its cell, then run this check again.",
    )


def _not_yet(where, case, problem, show_expected):
    lines = [f"not yet: {where}", f"  input:    {_show_args(case.args)}"]
    if case.reveal:
        lines.append(f"  expected: {show_expected(case.expected)}")
    lines += [f"  problem:  {problem}", f"  hint:     {case.hint}"]
    return Feedback(NOT_YET, "\n".join(lines), case.label)
