"""The package's layers: imports only go downwards, and there is no circle.

    course    lesson/course/     self-checks, figures, widgets, the student copies
    numerics  lesson/numerics/   the stiff cases, the exact reference, the report
    tracer    lesson/tracer/     surfaces, scenes, scene files
    formulas  lesson/*.py        one formula a module (plane, sphere, ...), and their helpers

The command line (`lesson.cli`, `lesson.__main__`) sits on top and may use
any layer; `lesson/__init__.py` exports the tracer's and the formulas' API.
Every import counts, function-level ones too, since hiding an import in a
function hides a dependency, not removes it.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "lesson"
RANK = {"formulas": 0, "tracer": 1, "numerics": 2, "course": 3, "cli": 4}


def module_name(path):
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def layer(module):
    """The layer of a module of the package, by its folder."""
    parts = module.split(".")
    if len(parts) > 1 and parts[1] in ("tracer", "numerics", "course"):
        return parts[1]
    if module in ("lesson.cli", "lesson.__main__"):
        return "cli"
    return "formulas"


def imports(path):
    """The modules of the package that `path` imports, anywhere in it."""
    here = module_name(path)
    package = here if path.name == "__init__.py" else here.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "lesson"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            elif node.module and node.module.split(".")[0] == "lesson":
                target = node.module
            else:
                continue
            for alias in node.names:  # `from lesson import sphere` imports lesson.sphere
                sub = f"{target}.{alias.name}"
                found.add(sub if module_path(sub) else target)
    return found - {here}


def module_path(module):
    base = PACKAGE.parent.joinpath(*module.split("."))
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


GRAPH = {module_name(p): imports(p) for p in sorted(PACKAGE.rglob("*.py"))}


@pytest.mark.parametrize("module", sorted(GRAPH))
def test_imports_only_go_down(module):
    if module == "lesson":  # the package's front door re-exports the public API
        return
    upward = sorted(m for m in GRAPH[module] if m in GRAPH and RANK[layer(m)] > RANK[layer(module)])
    assert not upward, f"{module} ({layer(module)}) imports the higher layer(s): {upward}"


def test_no_import_circle():
    state, stack, circles = {}, [], []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for n in sorted(GRAPH.get(m, ())):
            if n == "lesson" or n not in GRAPH:
                continue
            if state.get(n) == "open":
                circles.append(" -> ".join(stack[stack.index(n) :] + [n]))
            elif n not in state:
                visit(n)
        stack.pop()
        state[m] = "done"

    for m in sorted(GRAPH):
        if m not in state:
            visit(m)
    assert not circles, "import circles:\n" + "\n".join(circles)


def test_the_graph_is_read():
    # A control: the checker sees function-level and relative imports.
    assert "lesson.tracer.scene" in GRAPH["lesson.tracer.scenefile"]
    assert "lesson.sphere" in GRAPH["lesson.tracer.kinds.sphere"]
    assert "lesson.numerics.report" in GRAPH["lesson.cli"]
