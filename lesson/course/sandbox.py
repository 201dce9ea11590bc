"""Running a student's code safely: stopped at a time limit, never raising into the check.

`attempt(work, seconds)` calls work() and returns an `Outcome`: its value, or
what it raised (any BaseException: SystemExit, GeneratorExit...), or that time
ran out. In the main thread a repeating SIGALRM timer stops it (pure-Python
loops, sleeps, loops that catch the interrupt); elsewhere it runs in a daemon
thread that is asked to stop. `lesson.course.checks` describes what no limit
can stop. Only the user's interrupt (KeyboardInterrupt) is raised again, by
the callers.

>>> attempt(lambda: 1 / 0, 1.0).error
ZeroDivisionError('division by zero')
>>> attempt(lambda: time.sleep(10), 0.1).timed_out
True
"""

import math
import signal
import sys
import threading
import time
import warnings
from typing import NamedTuple

import numpy as np


class _TimeUp(BaseException):
    """Raised into the student's code when its time is up (private: nobody else raises it)."""


STOPS = (KeyboardInterrupt, _TimeUp)  # never caught as feedback by the graders


class Outcome(NamedTuple):
    """What came of running some code: its value, or what it raised, or that time ran out."""

    value: object = None
    error: BaseException | None = None
    timed_out: bool = False


def attempt(work, seconds):
    """work() with warnings silenced, stopped after `seconds`: an Outcome, never an exception.

    Warnings from the student's code (numpy's "invalid value in sqrt") are
    silenced: the comparison reports what came of them.
    """
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        if math.isinf(seconds):
            value, error, late = _call(work) + (False,)
        elif hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread():
            value, error, late = _Alarm(seconds).run(work)
        else:
            value, error, late = _run_in_thread(work, seconds)
    if late or isinstance(error, _TimeUp):
        return Outcome(timed_out=True)
    return Outcome(value, error)


def _call(work):
    """(work(), None), or (None, what it raised): SystemExit, GeneratorExit... are feedback too."""
    try:
        return work(), None
    except BaseException as e:
        return None, e


# The modules of the callbacks that the garbage collector runs for weak references
# (a WeakValueDictionary's `remove`): an exception raised there cannot reach the
# student's code, and Python only prints it ("Exception ignored in ...").
_UNRAISABLE = frozenset({"weakref", "_weakrefset"})


def _ours(frame):
    """Whether _TimeUp must not be raised in `frame`: this module's own code, whose
    clean-up must run, or a weak reference's callback, which would swallow it."""
    return frame.f_globals is globals() or frame.f_globals.get("__name__") in _UNRAISABLE


class _Alarm:
    """A SIGALRM timer for code running in the main thread.

    At the limit, and then every `tick` seconds, the handler raises _TimeUp in
    the code that is running (a raising handler also ends a time.sleep). Code
    that catches it and goes on gets a line tracer too, which raises again on
    its next line outside the `try`. Neither raises in this module's own
    frames, so the clean-up here always runs; it restores the previous handler,
    timer and tracer.
    """

    tick = 0.05

    def __init__(self, seconds):
        self.seconds, self.active, self.fired = seconds, False, False

    def on_signal(self, signum, frame):
        if not self.active:
            return
        self.fired = True
        if frame is None or _ours(frame):
            return  # our own code (or a callback) is finishing: the next tick comes soon
        sys.settrace(self.trace)
        while frame is not None and not _ours(frame):
            frame.f_trace = self.trace
            frame = frame.f_back
        raise _TimeUp

    def trace(self, frame, event, arg):
        if not self.active or _ours(frame):
            return None
        if event == "exception":  # raising here would replace it inside the student's try
            return self.trace
        raise _TimeUp

    def run(self, work):
        try:
            previous = signal.signal(signal.SIGALRM, self.on_signal)
        except ValueError:  # not the main interpreter
            return _run_in_thread(work, self.seconds)
        tracer, started = sys.gettrace(), time.monotonic()
        self.active = True
        delay, interval = signal.setitimer(signal.ITIMER_REAL, self.seconds, self.tick)
        try:  # nothing but this module's code and C until the tracer is put back
            value, error = _call(work)
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            sys.settrace(tracer)
            for _ in range(3):  # a signal already on its way reaches the still silent handler
                self.active = False
            signal.signal(signal.SIGALRM, signal.SIG_DFL if previous is None else previous)
            if delay:  # somebody else's timer was running: let it go on
                left = delay - (time.monotonic() - started)
                signal.setitimer(signal.ITIMER_REAL, max(left, 1e-6), interval)
        return value, error, self.fired


def _run_in_thread(work, seconds):
    """work() in a daemon thread, asked to stop (an async _TimeUp) if it runs past `seconds`."""
    box = []

    def target():
        with np.errstate(all="ignore"):  # numpy's error state is the thread's own
            box.append(_call(work))

    worker = threading.Thread(target=target, daemon=True, name="lesson.course.checks")
    worker.start()
    try:
        worker.join(seconds)
    finally:
        if worker.is_alive():
            _stop_thread(worker)
    return box[0] + (False,) if box else (None, None, True)


def _stop_thread(worker, tries=10):
    try:
        import ctypes

        set_async_exc = ctypes.pythonapi.PyThreadState_SetAsyncExc
    except (ImportError, AttributeError):  # not CPython: the thread runs on
        return
    for _ in range(tries):
        set_async_exc(ctypes.c_ulong(worker.ident), ctypes.py_object(_TimeUp))
        worker.join(_Alarm.tick)
        if not worker.is_alive():
            return
    # It sleeps in C, or swallows the exception: it runs on. (While it is asleep with the
    # exception pending, CPython 3.11 is slow to deliver the main thread's signals.)


def quietly(make, fallback, seconds):
    """make() (text about the student's objects) under the time limit, else `fallback`."""
    outcome = attempt(make, seconds)
    if isinstance(outcome.error, KeyboardInterrupt):
        raise outcome.error
    return fallback if outcome.error is not None or outcome.timed_out else outcome.value
