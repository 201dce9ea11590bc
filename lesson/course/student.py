"""Make the student notebooks from the solution notebooks: `python -m lesson.course.student`.

`solutions/` is the only copy edited by hand. In its code cells, a solution
region is marked by two comment lines (as nbgrader does):

    def hit_plane(p0, v0, n):
        # BEGIN SOLUTION
        ...the answer...
        # END SOLUTION

The student version replaces the region by a stub at the indentation of the
BEGIN line, `raise NotImplementedError("your code here")` unless the BEGIN
line names another stub after a colon (`# BEGIN SOLUTION: answer = None`).
A markdown cell tagged `solution` becomes "*Your answer here.*". Outputs,
execution counts and stored widget state are removed; the self-check cells
stay, and answer "not answered yet" until the student has written the code.

    python -m lesson.course.student                 # solutions/ -> notebooks/
    python -m lesson.course.student --check         # exit 1 if notebooks/ is out of date
    python -m lesson.course.student --execute       # first run solutions/ and store outputs

The notebooks are plain JSON, written as nbformat writes them (sorted keys,
one-space indent), so this needs no Jupyter package; `--execute` needs nbclient
and runs each notebook in the `python3` kernel. The default folders are those
of the checkout this module lives in (an editable install); pass `--solutions`
and `--notebooks` otherwise.
"""

import argparse
import json
import re
import sys
from pathlib import Path

BEGIN = re.compile(r"^(?P<indent>[ \t]*)# BEGIN SOLUTION(?::\s*(?P<stub>.*\S))?\s*$")
END = re.compile(r"^[ \t]*# END SOLUTION\s*$")
STUB = 'raise NotImplementedError("your code here")'
MARKDOWN_STUB = "*Your answer here.*"
ROOT = Path(__file__).resolve().parents[2]  # the checkout: lesson/course/student.py


class MarkerError(ValueError):
    """A solution region that does not open and close properly."""


def strip_solutions(source, where="cell"):
    """The source with every solution region replaced by its stub.

    >>> print(strip_solutions("def f(x):\\n    # BEGIN SOLUTION\\n    return 2 * x\\n    # END SOLUTION"))
    def f(x):
        # YOUR CODE HERE
        raise NotImplementedError("your code here")
    >>> print(strip_solutions("# BEGIN SOLUTION: answer = None\\nanswer = 42\\n# END SOLUTION"))
    # YOUR CODE HERE
    answer = None
    """
    out, inside = [], False
    for line in source.splitlines():
        m = BEGIN.match(line)
        if m:
            if inside:
                raise MarkerError(f"{where}: BEGIN SOLUTION inside a solution region")
            inside = True
            indent = m["indent"]
            out += [f"{indent}# YOUR CODE HERE", indent + (m["stub"] or STUB)]
        elif END.match(line):
            if not inside:
                raise MarkerError(f"{where}: END SOLUTION without BEGIN SOLUTION")
            inside = False
        elif not inside:
            out.append(line)
    if inside:
        raise MarkerError(f"{where}: BEGIN SOLUTION without END SOLUTION")
    return "\n".join(out)


def _source(cell):
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else src


def _lines(text):
    """A cell source as nbformat stores it: a list of lines, each but the last ending in \\n."""
    return text.splitlines(keepends=True)


def student_notebook(nb, where="notebook"):
    """A new notebook dict: the student version of the solution notebook `nb`."""
    cells = []
    for k, cell in enumerate(nb["cells"]):
        cell = json.loads(json.dumps(cell))  # a deep copy
        tags = cell.get("metadata", {}).get("tags", [])
        if "solution" in tags and cell["cell_type"] == "markdown":
            cell["source"] = _lines(MARKDOWN_STUB)
        elif cell["cell_type"] == "code":
            cell["source"] = _lines(strip_solutions(_source(cell), f"{where} cell {k}"))
            cell["outputs"] = []
            cell["execution_count"] = None
        cell.get("metadata", {}).pop("execution", None)
        cells.append(cell)
    metadata = {k: v for k, v in nb.get("metadata", {}).items() if k != "widgets"}
    return {**nb, "cells": cells, "metadata": metadata}


def dumps(nb):
    """JSON text as nbformat writes it."""
    return json.dumps(nb, sort_keys=True, indent=1, ensure_ascii=False) + "\n"


def generate(solutions=ROOT / "solutions"):
    """{file name: student notebook text} for every notebook in `solutions`."""
    out = {}
    for path in sorted(Path(solutions).glob("*.ipynb")):
        nb = json.loads(path.read_text(encoding="utf-8"))
        out[path.name] = dumps(student_notebook(nb, path.name))
    return out


def differences(solutions=ROOT / "solutions", notebooks=ROOT / "notebooks"):
    """File names in `notebooks` that are missing, stale or not made from `solutions`."""
    wanted = generate(solutions)
    have = {p.name for p in Path(notebooks).glob("*.ipynb")}
    stale = [
        name
        for name, text in wanted.items()
        if not (Path(notebooks) / name).exists()
        or (Path(notebooks) / name).read_text(encoding="utf-8") != text
    ]
    return sorted(stale + sorted(have - set(wanted)))


def execute(path, timeout=120):
    """Run a solution notebook in place with nbclient and store its outputs."""
    import nbclient
    import nbformat

    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb,
        timeout=timeout,
        kernel_name="python3",
        resources={"metadata": {"path": str(Path(path).parent)}},
        store_widget_state=True,
    )
    client.execute()
    # Stored widget state holds random model ids and every redraw's PNG: leave it out.
    nb.metadata.pop("widgets", None)
    for cell in nb.cells:
        cell.metadata.pop("execution", None)
    nbformat.write(nb, path)


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="python -m lesson.course.student", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--solutions", type=Path, default=ROOT / "solutions")
    parser.add_argument("--notebooks", type=Path, default=ROOT / "notebooks")
    parser.add_argument(
        "--check",
        action="store_true",
        help="write nothing; exit 1 if notebooks/ differs from what would be made",
    )
    parser.add_argument(
        "--execute",
        action="store_true",
        help="first run every solution notebook and store its outputs",
    )
    args = parser.parse_args(argv)
    try:
        if args.check:
            stale = differences(args.solutions, args.notebooks)
            for name in stale:
                print(f"out of date: {args.notebooks / name}", file=sys.stderr)
            return 1 if stale else 0
        if args.execute:
            for path in sorted(args.solutions.glob("*.ipynb")):
                print(f"running {path}")
                execute(path)
        args.notebooks.mkdir(parents=True, exist_ok=True)
        for name, text in generate(args.solutions).items():
            (args.notebooks / name).write_text(text, encoding="utf-8")
            print(f"wrote {args.notebooks / name}")
    except MarkerError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
