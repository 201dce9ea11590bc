"""Fixtures shared by the tests."""

import pytest

from lesson.tracer.scene import _numba_available

HAVE_NUMBA = _numba_available()


@pytest.fixture(
    params=[
        "numpy",
        pytest.param("numba", marks=pytest.mark.skipif(not HAVE_NUMBA, reason="no numba")),
    ]
)
def each_backend(request, monkeypatch):
    """Run the test once per backend: every `Scene(backend="auto")` in it is that one."""
    monkeypatch.setenv("LESSON_BACKEND", request.param)
    return request.param
