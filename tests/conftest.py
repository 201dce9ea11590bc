"""Fixtures shared by the tests."""

import importlib.util

import pytest

HAVE_NUMBA = importlib.util.find_spec("numba") is not None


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
