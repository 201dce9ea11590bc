"""pytest configuration for the course notebooks.

Plain `python -m pytest` runs nbval on `solutions/` with strict comparison of
the stored outputs (each code cell is one test), sanitized by
`tests/nbval_sanitize.cfg`, in a kernel of the Python running pytest. The
student notebooks in `notebooks/` are run, not compared, by
`tests/test_notebooks.py`. Given `--nbval` or `--nbval-lax` on the command line,
nbval's own collection is used instead (for example
`python -m pytest --nbval-lax notebooks/`).
"""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent
SOLUTIONS = ROOT / "solutions"
SANITIZE = ROOT / "tests" / "nbval_sanitize.cfg"


def pytest_configure(config):
    opt = config.option
    if not hasattr(opt, "nbval"):  # nbval is not installed: the notebooks are not collected
        return
    if opt.nbval_sanitize_with is None:
        opt.nbval_sanitize_with = str(SANITIZE)
    if not opt.nbval_kernel_name:
        opt.nbval_current_env = True
    config.addinivalue_line("markers", "notebooks: a cell of a solution notebook, run by nbval")


def pytest_collect_file(file_path, parent):
    opt = parent.config.option
    if file_path.suffix != ".ipynb" or not hasattr(opt, "nbval"):
        return None
    if opt.nbval or opt.nbval_lax:
        return None  # nbval's own hook collects every notebook
    if file_path.parent == SOLUTIONS:
        from nbval.plugin import IPyNbFile

        return IPyNbFile.from_parent(parent, path=file_path)
    return None


def pytest_collection_modifyitems(config, items):
    for item in items:
        if Path(str(item.path)).parent == SOLUTIONS:
            item.add_marker(pytest.mark.notebooks)


# === Both backends of the tracer === #


def _have_numba():
    from lesson.tracer.scene import _numba_available

    return _numba_available()


@pytest.fixture(
    params=[
        "numpy",
        pytest.param("numba", marks=pytest.mark.skipif(not _have_numba(), reason="no numba")),
    ]
)
def each_backend(request, monkeypatch):
    """Run the test once per backend: every `Scene(backend="auto")` in it is that one.

    Here rather than in tests/conftest.py: a second conftest module under tests/
    would clash with tests/browser/conftest.py (the folders are not packages).
    """
    monkeypatch.setenv("LESSON_BACKEND", request.param)
    return request.param
