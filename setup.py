"""Everything is in pyproject.toml except one file that setuptools cannot be told to install: the
``.pth`` file below, added to the root of every wheel this project builds (``pip install .`` and
``pip install -e .`` alike), so that pip puts it in site-packages and removes it on uninstall.

Why: Ctrl-C while the ``ppl-ige`` command starts must be one ``interrupted:`` line and exit status
130 (issue 30). Python reports a ``KeyboardInterrupt`` while its ``site`` module runs the
installed packages' ``.pth`` files as "Fatal Python error: init_import_site" with a traceback, and
an editable install's path finder (imported by setuptools' ``.pth`` file) is most of that time;
the ``ppl-ige`` script's first line runs only after it. ``site`` runs a site-packages folder's
``.pth`` files in sorted order, so this one (``00-...``) runs first and installs the same handler
as :mod:`ppl_ige.command_start` in the ``ppl-ige`` command (and does nothing in any other process).
"""

import base64
import hashlib
import zipfile
from pathlib import Path

from setuptools import setup
from setuptools.command.bdist_wheel import bdist_wheel
from setuptools.command.editable_wheel import editable_wheel

PTH_NAME = "00-ppl-ige-ctrl-c.pth"
PTH = (
    "# ppl_ige (setup.py): Ctrl-C while the ppl-ige command starts is one line and exit status 130.\n"
    "# Python's site module runs the import line below in every process of this environment, before\n"
    "# the other .pth files; it does something only in the ppl-ige command.\n"
    "import _signal, os, sys; "
    'os.path.basename(sys.argv[0] if sys.argv else "").removesuffix(".exe") == "ppl-ige" and '
    "_signal.signal(_signal.SIGINT, lambda signum, frame: (os.write(2, "
    'b"interrupted: Ctrl-C: stopped while starting; nothing was written\\n"), os._exit(130)))\n'
).encode()


def add_pth(wheel: Path) -> None:
    """Rewrite ``wheel`` with :data:`PTH` at its root and its line in the RECORD."""
    with zipfile.ZipFile(wheel) as old:
        entries = [(info, old.read(info)) for info in old.infolist()]
    if any(info.filename == PTH_NAME for info, _ in entries):
        return
    digest = base64.urlsafe_b64encode(hashlib.sha256(PTH).digest()).rstrip(b"=").decode()
    line = f"{PTH_NAME},sha256={digest},{len(PTH)}\n".encode()
    tmp = wheel.with_name(wheel.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as new:
        new.writestr(PTH_NAME, PTH)
        for info, data in entries:
            new.writestr(info, data + line if info.filename.endswith(".dist-info/RECORD") else data)
    tmp.replace(wheel)


def with_pth(command):
    class WithPth(command):
        def run(self):
            before = set(Path(self.dist_dir).glob("*.whl"))
            super().run()
            for wheel in set(Path(self.dist_dir).glob("*.whl")) - before:
                add_pth(wheel)
    WithPth.__name__ = command.__name__
    return WithPth


setup(cmdclass={"bdist_wheel": with_pth(bdist_wheel), "editable_wheel": with_pth(editable_wheel)})
