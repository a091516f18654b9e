"""models/btom/'s layout (issue 29): its import graph has no circle and data/ imports nothing
else of the family; no module over 400 lines; every old flat module path still imports, warns
with the new path and is the new module itself, for one release."""

from __future__ import annotations

import ast
import importlib
import sys
import warnings
from pathlib import Path

import pytest

import ppl_ige.models.btom as btom
from ppl_ige.models.btom._moved import MOVED

ROOT = Path(btom.__file__).parent
PACKAGE = "ppl_ige.models.btom"


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    parts = parts[:-1] if parts[-1] == "__init__" else parts
    return ".".join((PACKAGE,) + parts)


def _imports(path: Path) -> set[str]:
    """The family modules ``path`` imports, anywhere in it (function-level imports too)."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")
                up = up[:len(up) - (node.level - 1)]
                base = ".".join(up + ([base] if base else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        else:
            continue
        for t in targets:
            while t.startswith(PACKAGE + ".") and not _exists(t):
                t = t.rpartition(".")[0]
            if t.startswith(PACKAGE + ".") and t != name:
                out.add(t)
    return out


def _exists(name: str) -> bool:
    rel = Path(*name[len(PACKAGE) + 1:].split("."))
    return (ROOT / rel).with_suffix(".py").is_file() or (ROOT / rel / "__init__.py").is_file()


GRAPH = {_module_name(p): _imports(p) for p in ROOT.rglob("*.py") if "__pycache__" not in p.parts}


def test_no_import_circle():
    """Depth-first search for a cycle in the module graph (packages' __init__ included)."""
    state, stack = {}, []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for n in GRAPH.get(m, ()):
            if state.get(n) == "open":
                raise AssertionError(" -> ".join(stack[stack.index(n):] + [n]))
            if n not in state:
                visit(n)
        stack.pop()
        state[m] = "done"

    for m in sorted(GRAPH):
        if m not in state:
            visit(m)


def test_data_imports_nothing_else_of_the_family():
    data = f"{PACKAGE}.data"
    for m, targets in GRAPH.items():
        if m == data or m.startswith(data + "."):
            outside = {t for t in targets if not (t == data or t.startswith(data + "."))}
            assert not outside, (m, outside)


def test_modules_are_at_most_400_lines():
    long = {p.name: n for p in ROOT.rglob("*.py") if (n := p.read_text().count("\n")) > 400}
    assert not long


@pytest.mark.parametrize("old", sorted(MOVED))
def test_old_paths_warn_and_are_the_new_modules(old, monkeypatch):
    monkeypatch.delitem(sys.modules, f"{PACKAGE}.{old}", raising=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        __import__(f"{PACKAGE}.{old}")                 # an import statement's own call
    module = sys.modules[f"{PACKAGE}.{old}"]
    new = importlib.import_module(f"{PACKAGE}.{MOVED[old]}")
    assert module is new and module.__spec__.name == new.__name__
    messages = [str(w.message) for w in caught if issubclass(w.category, DeprecationWarning)]
    assert messages == [f"{PACKAGE}.{old} is deprecated: use {new.__name__}; "
                        "the old name goes in the next release"]
    assert caught[0].filename == __file__           # pointed at the importing line, not importlib


def test_the_old_people_names_warn_and_resolve():
    from ppl_ige.models.btom.data import judgments

    people = importlib.import_module(f"{PACKAGE}.people")
    people.__dict__.pop("read_people_csv", None)
    with pytest.warns(DeprecationWarning, match="data.judgments.read_people_csv"):
        assert people.read_people_csv is judgments.read_people_csv
    with pytest.raises(AttributeError):
        people.no_such_name
