"""Sphinx configuration of the ppl_ige documentation (issue 18).

Build from the repository root (README, "Documentation")::

    sphinx-build -W --keep-going -b html docs docs/_build/html

Sphinx reads only files under ``docs/``, so at configuration time this file copies what lives
elsewhere into ``docs/_generated/`` (git-ignored): the tutorial notebooks, rendered with their
stored outputs, and ``benchmarks/RESULTS.md`` with the ``results_*.md`` files it links to, so
the results page cannot drift from RESULTS.md.
"""

from __future__ import annotations

import concurrent.futures
import importlib
import importlib.util
import os
import re
import shutil
import urllib.request
from pathlib import Path

from sphinx.util import logging

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
GENERATED = DOCS / "_generated"

os.environ.setdefault("MUJOCO_GL", "osmesa")
os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
os.environ.setdefault("MPLBACKEND", "Agg")

project = "ppl_ige"
author = "the ppl_ige authors"
copyright = "the ppl_ige authors"
release = version = "0.1.0"

extensions = [
    "myst_nb",                  # Markdown (MyST) pages and the tutorial notebooks
    "sphinx.ext.autodoc",       # the API reference, from the reST-field docstrings (:param x:)
    "sphinx.ext.autosummary",   # one generated page per public module
    "sphinx.ext.intersphinx",   # links into Pyro's, PyTorch's, NumPy's and MuJoCo's docs
    "sphinx.ext.viewcode",
]

templates_path = ["api/_templates"]
exclude_patterns = ["_build", "api/_templates", "Thumbs.db", ".DS_Store", "**.ipynb_checkpoints"]
# .rst first: autosummary writes its stubs with the first suffix.
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
root_doc = "index"

html_theme = "furo"
html_title = "ppl_ige"

# --- MyST and notebooks -------------------------------------------------------------------------
myst_enable_extensions = ["colon_fence", "deflist", "dollarmath"]
myst_heading_anchors = 3                # "#a-section" links resolve (and a broken one is a warning)
nb_execution_mode = "off"               # render the stored outputs; CI runs the notebooks themselves
nb_merge_streams = True

# --- autodoc / autosummary ----------------------------------------------------------------------
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {
    "members": True,
    "show-inheritance": True,
    # Package __init__ modules re-export their submodules' names in __all__; ignoring __all__
    # documents every object once, at the module that defines it (no duplicate descriptions).
    "ignore-module-all": True,
}
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
# Optional packages that some module imports: mocked when they are not installed.
autodoc_mock_imports = [name for name in ("pylsl",) if importlib.util.find_spec(name) is None]

# --- intersphinx, offline-safe ------------------------------------------------------------------
_INVENTORIES = {
    "python": "https://docs.python.org/3/",
    "pyro": "https://docs.pyro.ai/en/stable/",
    "torch": "https://docs.pytorch.org/docs/stable/",
    "numpy": "https://numpy.org/doc/stable/",
    "mujoco": "https://mujoco.readthedocs.io/en/stable/",
}


def _reachable(url: str, timeout: float = 3.0) -> bool:
    """Whether ``url``'s ``objects.inv`` answers within ``timeout`` seconds."""
    try:
        with urllib.request.urlopen(url + "objects.inv", timeout=timeout) as response:
            return response.status == 200
    except Exception:
        return False


if os.environ.get("PPL_IGE_DOCS_OFFLINE"):
    intersphinx_mapping = {}
else:
    with concurrent.futures.ThreadPoolExecutor(len(_INVENTORIES)) as _pool:     # probed at once: <= 3 s
        _up = dict(zip(_INVENTORIES, _pool.map(_reachable, _INVENTORIES.values())))
    intersphinx_mapping = {name: (url, None) for name, url in _INVENTORIES.items() if _up[name]}
intersphinx_timeout = 5
# Offline, references into those projects stay plain text: without nitpicky mode an unresolved
# reference is not a warning, so the build is the same clean build, with fewer links.


# --- files from outside docs/ -------------------------------------------------------------------
def _copy_tutorials() -> None:
    """tutorials/*.ipynb -> _generated/tutorials/, unchanged (their stored outputs are rendered)."""
    target = GENERATED / "tutorials"
    shutil.rmtree(target, ignore_errors=True)
    target.mkdir(parents=True)
    for notebook in sorted((ROOT / "tutorials").glob("*.ipynb")):
        shutil.copy2(notebook, target / notebook.name)


_LINK = re.compile(r"(\]\()([^)\s]+)(\))")


def _results_link(match: re.Match) -> str:
    """A relative link of benchmarks/*.md, rewritten for _generated/results/."""
    url = match.group(2)
    if re.match(r"^[a-z]+:", url) or url.startswith("#"):
        return match.group(0)
    path, _, anchor = url.partition("#")
    resolved = (ROOT / "benchmarks" / path).resolve()
    if resolved.parent == ROOT / "benchmarks" and resolved.suffix == ".md":
        new = path                                          # copied beside it
    elif resolved.is_relative_to(DOCS):
        new = os.path.relpath(resolved, GENERATED / "results")
    else:
        return match.group(0)
    return match.group(1) + new + ("#" + anchor if anchor else "") + match.group(3)


_DOCS_FIGURE = re.compile(r"`docs/([\w.-]+\.png)`")


def _copy_results() -> None:
    """benchmarks/RESULTS.md and the results_*.md it links to -> _generated/results/.

    Relative links are rewritten to resolve from there; a figure named in the text as
    ``docs/NAME.png`` becomes a link to that figure.
    """
    target = GENERATED / "results"
    shutil.rmtree(target, ignore_errors=True)
    target.mkdir(parents=True)
    for source in [ROOT / "benchmarks" / "RESULTS.md", *sorted((ROOT / "benchmarks").glob("results_*.md"))]:
        text = _LINK.sub(_results_link, source.read_text(encoding="utf-8"))
        text = _DOCS_FIGURE.sub(lambda m: f"[`docs/{m.group(1)}`](../../{m.group(1)})"
                                if (DOCS / m.group(1)).exists() else m.group(0), text)
        (target / source.name).write_text(text, encoding="utf-8")


_copy_tutorials()
_copy_results()


# --- references to re-exported names ------------------------------------------------------------
def _canonical_name(target: str, module: str | None) -> str | None:
    """The defining module's name of ``target`` (``ppl_ige.inference.enumerate`` ->
    ``ppl_ige.inference.enumeration.enumerate``), found by importing; None if there is none."""
    candidates = [target] if not module else [f"{module}.{target}", target]
    for name in candidates:
        parts = name.split(".")
        for i in range(len(parts) - 1, 0, -1):
            try:
                obj = importlib.import_module(".".join(parts[:i]))
            except Exception:
                continue
            try:
                for attr in parts[i:]:
                    obj = getattr(obj, attr)
            except AttributeError:
                break
            owner = getattr(obj, "__module__", None)
            qualname = getattr(obj, "__qualname__", None)
            if isinstance(obj, type(importlib)):
                return obj.__name__
            if owner and qualname:
                return f"{owner}.{qualname}"
            break
    return None


_logger = logging.getLogger(__name__)


def _missing_reference(app, env, node, contnode):
    """Resolve a reference to a re-exported name at the object's defining module, and make an
    unresolvable ``ppl_ige`` reference in the hand-written pages a warning (an error under -W),
    so a guide that names an API object that does not exist fails the build."""
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "")
    canonical = _canonical_name(target, node.get("py:module"))
    if canonical and canonical != target:
        domain = env.get_domain("py")
        for reftype in (node["reftype"], "obj"):
            resolved = domain.resolve_xref(env, node["refdoc"], app.builder, reftype, canonical, node,
                                           contnode)
            if resolved is not None:
                return resolved
    if target.startswith("ppl_ige") and not node["refdoc"].startswith("api/"):
        _logger.warning("API reference not found: %s", target, location=node, type="ppl_ige", subtype="ref")
    return None


def setup(app):
    app.connect("missing-reference", _missing_reference)
