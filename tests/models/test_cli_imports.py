"""The command line's import arrows (issue 29): ``ppl_ige.models.cli`` (the registry and ``main``)
imports the families' command modules; they and everything else import the shared pieces from the
leaf :mod:`ppl_ige.models.common.cli_support`, never ``cli`` back; ``models/common`` imports no
family; and no circle runs through a command module (``reach``'s used to: command.py <->
mjcf_command.py, and ``grid-game``'s command.py <-> observe.py).

Read from the source with :mod:`ast` (imports inside functions included, as they run when the
command does), so the test needs no import of the models.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "models"
PACKAGES = {"ppl_ige": ROOT / "ppl_ige", "ppl_ige.models": MODELS, "ppl_ige.inference": ROOT / "inference"}
"""The installed packages and their folders (pyproject.toml's package-dir)."""


def _module(path: Path, root: Path = MODELS, package: str = "ppl_ige.models") -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join([package, *(parts[:-1] if parts[-1] == "__init__" else parts)])


def import_graph(packages=None) -> dict[str, set[str]]:
    """Every module of ``packages`` (package -> folder; default models/ alone) -> the modules of
    those packages it imports (at the top or in a function)."""
    packages = {"ppl_ige.models": MODELS} if packages is None else packages
    paths = {}
    for package, root in packages.items():
        paths.update({_module(p, root, package): p for p in root.rglob("*.py")
                      if package != "ppl_ige" or MODELS not in p.parents})
    graph = {}
    for name, path in paths.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        edges = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                    base = ".".join(up + ([node.module] if node.module else []))
                candidates = [[f"{base}.{a.name}", base] for a in node.names]
            elif isinstance(node, ast.Import):
                candidates = [[a.name] for a in node.names]
            else:
                continue
            for names in candidates:
                hit = next((c for c in names if c in paths and c != name), None)
                if hit:
                    edges.add(hit)
        graph[name] = edges
    return graph


def _cycles(graph) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index, low, stack, on, found, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def _command_layer(name: str) -> bool:
    leaf = name.rsplit(".", 1)[-1]
    return (leaf in ("cli", "cli_checks", "command", "records") or leaf.endswith("_command")
            or name.startswith("ppl_ige.models.common"))


def test_no_module_imports_the_registry_back():
    graph = import_graph()
    back = sorted(m for m, edges in graph.items() if "ppl_ige.models.cli" in edges)
    assert back == [], f"import ppl_ige.models.common.cli_support instead of ppl_ige.models.cli: {back}"
    assert graph["ppl_ige.models.common.cli_support"] == set(), "cli_support is a leaf: no model imports"


def test_the_shared_modules_import_no_family():
    graph = import_graph()
    for name, edges in graph.items():
        if name.startswith("ppl_ige.models.common"):
            up = sorted(e for e in edges if not e.startswith("ppl_ige.models.common"))
            assert up == [], f"{name} imports a family: {up}"


def test_no_circle_runs_through_a_command_module():
    circles = [c for c in _cycles(import_graph()) if any(_command_layer(m) for m in c)]
    assert circles == [], circles


KNOWN_CIRCLES: list[list[str]] = []
"""Circles allowed for now, each with its reason (none)."""


def test_no_module_of_the_engine_or_the_models_is_in_an_import_circle():
    """Every module of ppl_ige/, inference/ and models/ (issue 29: not only the command modules;
    coordination's model <-> observer was one, through a type hint: the scene is now below both)."""
    circles = [c for c in _cycles(import_graph(PACKAGES)) if c not in KNOWN_CIRCLES]
    assert circles == [], circles


def test_the_graph_sees_a_circle():
    """The check itself: a made-up circle is found."""
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_moved_names_still_read_from_cli_with_a_warning():
    """``ppl_ige.models.cli.<name>`` of a moved name is the leaf module's object, after a
    ``DeprecationWarning`` naming the new place (docs/changelog.md)."""
    import warnings

    import ppl_ige.models.cli as cli
    from ppl_ige.models.common import cli_support

    for name in ("CliError", "add_command", "output_file", "print_json", "save_figure", "seed",
                 "Interrupted"):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            value = getattr(cli, name)
        assert value is getattr(cli_support, name)
        said = [str(w.message) for w in caught if issubclass(w.category, DeprecationWarning)]
        new = f"ppl_ige.models.common.cli_support.{name}"
        assert said == [f"ppl_ige.models.cli.{name} is deprecated: use {new}; the old name goes in the next "
                        "release"]
    assert not hasattr(cli_support, "finite_at_least") and not hasattr(cli, "finite_at_least")
