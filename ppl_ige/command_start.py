"""Ctrl-C while the ``ppl-ige`` command starts: one line and exit status 130, from the first
line of project code that runs.

``ppl_ige/__init__.py`` imports this module before anything else, so when this process is the
``ppl-ige`` command its ``SIGINT`` handler is in place before the engine's, the models' or the
command modules' imports run (``ppl_ige.models.cli`` replaces it with Python's own once
``main`` runs, and reports Ctrl-C there). It imports only the interpreter's built-in modules:
the C module ``_signal`` (importing ``signal`` itself takes long enough to be interrupted).

Earlier still, the same handler is installed by ``00-ppl-ige-ctrl-c.pth`` (written by the
project's ``setup.py`` into site-packages), which Python's :mod:`site` runs before the other
``.pth`` files, an editable install's path finder among them, and before the ``ppl-ige``
script's first line. What no project code can reach: a ``SIGINT`` before the interpreter has
installed its own handler ends the process by the signal (nothing printed; a shell reports
status 130), and one while :mod:`site` runs before it reaches site-packages is reported by
Python itself ("Fatal Python error: init_import_site").

Imported by a library user or a test, the module does nothing.
"""

import _signal
import os
import sys


def _interrupted_at_start(signum, frame):  # pragma: no cover - exercised by a subprocess
    """Ctrl-C before the command's ``main`` runs (the imports): one line, exit 130, nothing written."""
    os.write(2, b"interrupted: Ctrl-C: stopped while starting; nothing was written\n")
    os._exit(130)


FROM_COMMAND = os.path.basename(sys.argv[0] if sys.argv else "").removesuffix(".exe") == "ppl-ige"
AS_COMMAND = FROM_COMMAND and "--multiprocessing-fork" not in getattr(sys, "orig_argv", ())
"""Whether this process is the ``ppl-ige`` command (not a library or test importing the package,
nor a worker process that multiprocessing started from it)."""

if AS_COMMAND:
    _signal.signal(_signal.SIGINT, _interrupted_at_start)
    # multiprocessing's resource tracker (started for the Dask workers, with this process's -W
    # options) warns of "leaked semaphore objects" when Ctrl-C stopped the workers mid-start, on
    # its own stderr after the command's last line; it cleans them up regardless.
    sys.warnoptions.append("ignore::UserWarning:multiprocessing.resource_tracker")
elif FROM_COMMAND:
    # A worker process of the command's local Dask cluster (spawned: it imports the ``ppl-ige``
    # script as __mp_main__). Ctrl-C at a terminal reaches the whole process group; the command
    # stops its workers itself, so a worker ignores it rather than print its own traceback.
    _signal.signal(_signal.SIGINT, _signal.SIG_IGN)
