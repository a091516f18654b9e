"""The one deprecation mechanism (ppl_ige/deprecation.py): its message, the line it points at,
and that no other module of the engine or the families writes its own."""

from __future__ import annotations

import re
import sys
import warnings
from pathlib import Path

import pytest

from ppl_ige import deprecation

ROOT = Path(__file__).resolve().parents[2]


def _caught(read):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        value = read()
    return value, [w for w in caught if issubclass(w.category, DeprecationWarning)]


def test_the_message_names_old_and_new_and_points_at_the_callers_line():
    def old_function():
        deprecation.warn("old_function", "new_function", why="a reason")

    _, (w,) = _caught(old_function)
    assert str(w.message) == ("old_function is deprecated: use new_function (a reason); the old name goes in "
                              "the next release")
    assert w.filename == __file__


def test_renamed_exports_reads_a_local_or_a_dotted_name():
    namespace = {"new": 1}
    getattr_ = deprecation.renamed_exports("pkg.mod", {"old": "new", "moved": "ppl_ige.linalg.symmetrized"},
                                           namespace)
    value, (w,) = _caught(lambda: getattr_("old"))
    assert value == 1 and "pkg.mod.old is deprecated: use pkg.mod.new;" in str(w.message)
    from ppl_ige.linalg import symmetrized

    value, (w,) = _caught(lambda: getattr_("moved"))
    assert value is symmetrized and "use ppl_ige.linalg.symmetrized;" in str(w.message)
    with pytest.raises(AttributeError, match="'pkg.mod' has no attribute 'other'"):
        getattr_("other")


def test_the_replace_messengers_old_attribute_warns():
    from ppl_ige.handlers.replace import ReplaceMessenger

    def f(*args):
        return None

    value, (w,) = _caught(lambda: ReplaceMessenger("plan", f).fn)
    assert value is f
    assert "ReplaceMessenger.fn is deprecated: use ReplaceMessenger.implementation" in str(w.message)
    assert w.filename == __file__


def test_no_module_writes_its_own_deprecation_warning():
    """Every ``DeprecationWarning`` of ppl_ige/, inference/ and models/ is raised by
    ppl_ige/deprecation.py."""
    own = re.compile(r"DeprecationWarning\s*,|category\s*=\s*DeprecationWarning")
    found = []
    for folder in ("ppl_ige", "inference", "models"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if rel == "ppl_ige/deprecation.py":
                continue
            if own.search(path.read_text()):
                found.append(rel)
    assert found == []


def test_the_check_sees_an_own_warning():
    own = re.compile(r"DeprecationWarning\s*,|category\s*=\s*DeprecationWarning")
    assert own.search('warnings.warn("x", DeprecationWarning, stacklevel=2)')


def test_the_renamed_model_classes_warn_and_are_the_new_ones():
    import ppl_ige.models.grid_games.repeated as repeated
    import ppl_ige.models.manipulation as manipulation
    import ppl_ige.models.manipulation.goal_reading as goal_reading

    for module, old, new in ((repeated, "FilterResult", "MatchPosteriors"),
                             (goal_reading, "Demonstration", "SkillDemonstration"),
                             (manipulation, "Demonstration", "SkillDemonstration"),
                             (manipulation, "HandScene", "HandDescription")):
        value, (w,) = _caught(lambda: getattr(module, old))
        assert value is getattr(module, new)
        assert f"{module.__name__}.{old} is deprecated: use {module.__name__}.{new};" in str(w.message)
        assert w.filename == __file__


def test_a_moved_module_imports_at_its_old_path_with_a_warning(tmp_path, monkeypatch):
    (tmp_path / "movedpkg" / "sub").mkdir(parents=True)
    (tmp_path / "movedpkg" / "__init__.py").write_text("")
    (tmp_path / "movedpkg" / "sub" / "__init__.py").write_text("")
    (tmp_path / "movedpkg" / "sub" / "new.py").write_text("VALUE = 7\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(sys, "meta_path", list(sys.meta_path))      # the finder goes with the test
    deprecation.moved_modules("movedpkg", {"old": "sub.new"})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        import movedpkg.sub.new as new
        from movedpkg import old
    said = [w for w in caught if issubclass(w.category, DeprecationWarning)]
    assert old is new and old.VALUE == 7 and old.__spec__.name == "movedpkg.sub.new"
    assert [str(w.message) for w in said] == [
        "movedpkg.old is deprecated: use movedpkg.sub.new; the old name goes in the next release"]
    assert said[0].filename == __file__                 # the importing line, not the import machinery
    with pytest.raises(ModuleNotFoundError):
        import movedpkg.other  # noqa: F401
    for name in [m for m in sys.modules if m.split(".")[0] == "movedpkg"]:
        del sys.modules[name]


def test_from_import_of_an_old_name_warns_once():
    def read():
        from ppl_ige.inference import enumerate as old  # noqa: A004

        return old

    from ppl_ige.inference import enumerate_posterior

    value, said = _caught(read)
    assert value is enumerate_posterior and len(said) == 1 and said[0].filename == __file__
