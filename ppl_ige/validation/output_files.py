"""Writing an output file safely: checked before any work, written whole or not at all.

Every file a command writes (``--plot``, ``--out``, ``--per-frame``, ...) goes through this
module:

- :func:`check_output_path` (before any work): refuses a symlink (a writer would otherwise
  write onto whatever it points at), a path that exists and is not a regular file (``/dev/full``,
  a pipe, a socket: special files are no outputs), a name longer than the file system allows
  (with the suffixes of its side files, ``.run.json``), and an existing file unless
  ``overwrite``;
- :func:`atomic_output` (the write): the content goes to a temporary file beside the target,
  renamed onto it only when complete (``os.replace``, which replaces a symlink rather than
  following it); on any failure, ``KeyboardInterrupt`` included, the temporary file is removed,
  so a failed write leaves the target as it was and nothing beside it. A write that fails for
  want of space is one :class:`InputFileError` line naming the option and the file.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
from pathlib import Path

from .errors import InputFileError
from .text_files import special_kind

__all__ = ["check_output_path", "atomic_output", "write_failure", "name_max"]


def name_max(folder) -> int:
    """The longest file name (bytes) the file system of ``folder`` allows (255 where unknown)."""
    try:
        return int(os.pathconf(str(folder) or ".", "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):
        return 255


def check_output_path(path, what: str, *, overwrite: bool = False, sidecars=(),
                      existing_ok: bool = False) -> Path:
    """Refuse ``path`` as an output before any work (module docstring).

    :param what: the option, for the message (``"--plot"``).
    :param overwrite: an existing regular file may be replaced.
    :param sidecars: suffixes of side files written beside it (``".run.json"``): the longest
        must still make a name the file system allows.
    :param existing_ok: an existing regular file is the caller's to judge (a results table
        that ``--resume`` continues).
    :returns: ``path`` as a :class:`~pathlib.Path`.
    :raises InputFileError: a symlink, a special file, a name too long, an existing file without
        ``overwrite``.
    """
    path = Path(path)
    where = f"{what} {path}"
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        info = None
    except OSError as e:
        raise InputFileError(f"{where}: cannot be checked ({e.strerror or e})") from None
    if info is not None and stat.S_ISLNK(info.st_mode):
        raise InputFileError(f"{where} is a symbolic link: outputs are never written through one; "
                             "name the file itself")
    if info is not None and not stat.S_ISREG(info.st_mode):
        raise InputFileError(f"{where} is {special_kind(info.st_mode)}, not a file to write: "
                             "name a regular file")
    longest = max([len(s.encode()) for s in sidecars] + [0])
    most = name_max(path.parent)
    if len(path.name.encode()) + longest > most:
        beside = f" (with its side file's suffix {max(sidecars, key=len)!r})" if longest else ""
        raise InputFileError(f"{what}: the file name is {len(path.name.encode())} bytes{beside}, more "
                             f"than the {most} this file system allows: use a shorter name")
    if info is not None and not overwrite and not existing_ok:
        raise InputFileError(f"{where} exists: pass --overwrite to replace it, or name another file")
    return path


def write_failure(e: OSError, what: str, path) -> InputFileError:
    """The one-line error of a failed write of ``path`` (naming the option and the file)."""
    reason = e.strerror or str(e)
    if e.errno in (errno.ENOSPC, errno.EDQUOT):
        hint = f": free space on {Path(path).parent or '.'}, or write elsewhere"
    elif e.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        hint = ": write it to a folder you can write"
    else:
        hint = ""
    return InputFileError(f"{what}: cannot write {path} ({reason}){hint}")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_output(path, what: str, *, overwrite: bool = True):
    """A temporary path beside ``path`` to write into; renamed onto ``path`` when the block
    ends without an exception, removed otherwise.

    :param what: the option, for the messages.
    :param overwrite: an existing ``path`` may be replaced (checked again just before the
        rename, with the symlink and special-file checks of :func:`check_output_path`).
    :raises InputFileError: the target is refused, or the write or rename fails (the message
        names ``what`` and the file; a full disk says so).

    The temporary file has the target's suffix (matplotlib picks the format from it) and the
    permissions a new file gets (``0666`` less the umask).
    """
    path = Path(path)
    check_output_path(path, what, overwrite=overwrite)
    folder = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".ppl-ige-", suffix=".tmp" + path.suffix)
        os.close(fd)
        os.chmod(tmp, 0o666 & ~_umask())
    except OSError as e:
        raise write_failure(e, what, path) from None
    try:
        yield tmp
        check_output_path(path, what, overwrite=overwrite)
        os.replace(tmp, path)
    except OSError as e:
        raise write_failure(e, what, path) from None
    finally:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
