"""Old names and old call forms, kept for one release (docs/changelog.md): the one way the
library deprecates anything.

Every deprecation goes through :func:`warn`, so every old name says the same thing: a
``DeprecationWarning`` ``"<old> is deprecated: use <new>; the old name goes in the next
release"``, pointed at the caller's line. Three shapes of old name use it:

* a renamed **class attribute**: ``n_states = renamed("num_states")`` (:class:`renamed`);
* a renamed or moved **module name**: ``__getattr__ = renamed_exports(__name__, {"enumerate":
  "enumerate_posterior"}, globals())`` (PEP 562), the new name in the same module or, dotted, in
  another (``"ppl_ige.models.common.cli_support.CliError"``), imported when first read;
* an old **function or call form** (``car_body(...)``, ``replace(type, fn)``): the function calls
  ``warn("car_body", "ppl_ige.physics.build_car")`` and then the new code;
* a **moved module** (``import pkg.old_module`` when it is now ``pkg.sub.module``):
  :func:`moved_modules` answers the old paths with the new module itself.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

__all__ = ["warn", "renamed", "renamed_exports", "moved_modules", "NEXT_RELEASE"]

NEXT_RELEASE = "the old name goes in the next release"
"""The end of every deprecation message."""


def warn(old: str, new: str, *, why: str = "", stacklevel: int = 2) -> None:
    """The deprecation warning: ``"<old> is deprecated: use <new>[ (<why>)]; the old name goes in
    the next release"``.

    :param old: the old name or call form, as a user wrote it (``"ppl_ige.inference.enumerate"``).
    :param new: what to write instead, in full.
    :param why: an optional reason (``"the old name shadowed the built-in"``).
    :param stacklevel: as :func:`warnings.warn`'s, counted from the caller of this function
        (2: the line that called the caller).
    """
    reason = f" ({why})" if why else ""
    warnings.warn(f"{old} is deprecated: use {new}{reason}; {NEXT_RELEASE}", DeprecationWarning,
                  stacklevel=stacklevel + 1)


class renamed:
    """A class attribute under an attribute's old name: reading it warns (:func:`warn`, naming
    ``Class.new``) and returns the new attribute.

    ::

        class BeliefTransitions:
            n_states = renamed("num_states")
    """

    def __init__(self, new: str):
        self.new = new

    def __set_name__(self, owner, name):
        self.old, self.owner = name, owner.__name__

    def __get__(self, obj, objtype=None):
        if obj is None:
            return self
        warn(f"{self.owner}.{self.old}", f"{self.owner}.{self.new}")
        return getattr(obj, self.new)


def _from_import_check(frame) -> bool:
    """Whether ``frame`` is the import system asking whether a package has a name before
    ``from package import name`` reads it: that first look stays silent, so the statement warns
    once."""
    name = frame.f_code.co_filename
    return "importlib" in name and "_bootstrap" in name and frame.f_code.co_name == "_handle_fromlist"


def renamed_exports(module: str, names: dict[str, str], namespace: dict, why: str = ""):
    """A module's ``__getattr__`` (PEP 562) for its public names that were renamed or moved:
    reading an old name warns (:func:`warn`, naming the new one in full) and returns the new
    object.

    :param module: the module's ``__name__``.
    :param names: old name -> new name: a name defined in ``namespace``, or a dotted
        ``"package.module.name"`` elsewhere (imported on first read, so no import circle).
    :param namespace: the module's ``globals()``.
    :param why: a reason for the message (e.g. "the old name shadowed the built-in").
    :returns: the ``__getattr__`` function; other names raise ``AttributeError`` as usual.
    """

    def __getattr__(name):
        if name not in names:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        new = names[name]
        where, _, attr = new.rpartition(".")
        if not _from_import_check(sys._getframe(1)):
            warn(f"{module}.{name}", new if where else f"{module}.{new}", why=why)
        return getattr(importlib.import_module(where), attr) if where else namespace[new]

    return __getattr__



def _warn_moved(old: str, new: str) -> None:
    """:func:`warn` pointed at the line that imported ``old``: the first frame outside the import
    machinery (which :func:`warnings.warn` skips by itself) and this module."""
    frame, level = sys._getframe(1), 2
    while frame is not None:
        name = frame.f_code.co_filename
        internal = "importlib" in name and "_bootstrap" in name
        if not internal and name != __file__:
            break
        frame, level = frame.f_back, level + (not internal)
    warn(old, new, stacklevel=level)


class _Alias(importlib.abc.Loader):
    """Loads an old module path as the module at its new path (the same object)."""

    def __init__(self, new: str):
        self.new, self.spec = new, None

    def create_module(self, spec):
        _warn_moved(spec.name, self.new)
        module = importlib.import_module(self.new)
        self.spec = module.__spec__
        return module

    def exec_module(self, module) -> None:
        module.__spec__ = self.spec      # the import system wrote the old path's spec over it


class _MovedFinder(importlib.abc.MetaPathFinder):
    def __init__(self, package: str, moved: dict[str, str]):
        self.package, self.moved = package, dict(moved)

    def find_spec(self, fullname, path=None, target=None):
        head, _, tail = fullname.rpartition(".")
        if head != self.package or tail not in self.moved:
            return None
        return importlib.util.spec_from_loader(fullname, _Alias(f"{self.package}.{self.moved[tail]}"))


def moved_modules(package: str, moved: dict[str, str]) -> None:
    """Keep a package's moved modules importable at their old paths for one release.

    A finder last on ``sys.meta_path`` (put there once per package) answers only the old paths:
    ``import package.old`` warns (:func:`warn`, at the importing line, naming the new path) and
    binds the new module itself, so ``isinstance`` and ``monkeypatch`` see one module.

    :param package: the package's ``__name__``.
    :param moved: old module name (directly under ``package``) -> its new dotted path under
        ``package`` (``{"trucks_model": "trucks.model"}``).
    """
    for finder in sys.meta_path:
        if isinstance(finder, _MovedFinder) and finder.package == package:
            finder.moved.update(moved)
            return
    sys.meta_path.append(_MovedFinder(package, moved))
