"""The wheel holds every package: README's main command installs with ``pip install .`` (not
editable), which copies only the packages pyproject.toml lists, so a package left off the list
works in the editable test install and is missing for a user."""

from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_folder_is_in_the_wheel():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    folders = {}
    for package, folder in config["package-dir"].items():
        for init in (ROOT / folder).rglob("__init__.py"):
            relative = init.parent.relative_to(ROOT / folder)
            name = ".".join((package, *relative.parts)) if relative.parts else package
            folders[name] = init.parent
    assert len(folders) >= 20
    missing = sorted(set(folders) - listed)
    assert not missing, f"packages not in pyproject.toml's [tool.setuptools] packages: {missing}"
    assert not sorted(listed - set(folders)), "pyproject.toml lists packages that do not exist"
