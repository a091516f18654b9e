"""Reading an input file as text, with one-line errors: what the JSON and CSV readers share.

Bounded before and while reading: only a regular file is read (a device such as ``/dev/zero``,
a named pipe, which would block until a writer comes, or a socket is refused unless the
caller reads a stream), its size is checked before the first byte, and the bytes are counted
as they come, so a file that grows while it is read, or never ends, stops at the cap with a
message naming the option and the file instead of filling the machine's memory.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import InputFileError
from .limits import format_bytes

__all__ = ["read_text", "read_capped_bytes", "special_kind", "CHUNK_BYTES"]

CHUNK_BYTES = 1 << 20
"""Bytes read at a time (1 MiB)."""


def special_kind(mode: int) -> str | None:
    """What a file of ``mode`` (``os.stat``'s ``st_mode``) is when it is not a regular file ("a
    folder", "a device", "a named pipe", "a socket", "not a regular file"), else None; the words
    of every input's and output's refusal."""
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISFIFO(mode):
        return "a named pipe"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _too_large(where: str, size: str, max_bytes: int, kind: str, why: str | None) -> InputFileError:
    reason = why or f"a {kind} input may have"
    return InputFileError(f"{where}: {size}, more than the {format_bytes(max_bytes)} {reason} (not read "
                          "further: check it is the right file, or split it)")


def read_capped_bytes(path: Path, where: str, max_bytes: int, kind: str, *, stream: bool = False,
                      why: str | None = None) -> bytes:
    """The bytes of the file ``path``, at most ``max_bytes`` of them.

    :param stream: the option reads a stream: a named pipe or a character device is read
        (still capped) rather than refused.
    :param why: the cap's reason, for the message (default "a ``kind`` input may have").
    :raises InputFileError: not a regular file (unless ``stream``), larger than ``max_bytes``
        (before reading where the size is known, else as soon as the cap is passed), or an
        ``OSError`` (the file and the reason named).
    """
    info = os.stat(path)  # follows a symlink; never blocks, unlike opening a pipe
    kind_of = special_kind(info.st_mode)
    if kind_of == "a folder":
        raise IsADirectoryError(str(path))
    if kind_of is not None and not (stream and (stat.S_ISFIFO(info.st_mode) or stat.S_ISCHR(info.st_mode))):
        raise InputFileError(f"{where} is {kind_of}, not a regular file: name a file on disk")
    if kind_of is None and info.st_size > max_bytes:
        raise _too_large(where, format_bytes(info.st_size), max_bytes, kind, why)
    flags = os.O_RDONLY | getattr(os, "O_CLOEXEC", 0) | (0 if stream else getattr(os, "O_NONBLOCK", 0))
    fd = os.open(path, flags)
    with os.fdopen(fd, "rb", buffering=0) as fh:
        if not stream and special_kind(os.fstat(fd).st_mode) is not None:  # swapped since the stat
            raise InputFileError(f"{where} is {special_kind(os.fstat(fd).st_mode)}, not a regular file")
        chunks, total = [], 0
        while True:
            chunk = fh.read(min(CHUNK_BYTES, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > max_bytes:
                raise _too_large(where, f"more than {format_bytes(max_bytes)}", max_bytes, kind, why)
    return b"".join(chunks)


def read_text(path, where: str, max_bytes: int, kind: str, *, stream: bool = False,
              why: str | None = None) -> str:
    """The UTF-8 text of ``path`` (a path, or a package resource with ``read_bytes``; a leading
    byte-order mark dropped), read through :func:`read_capped_bytes` (a regular file, at most
    ``max_bytes``).

    :param where: how the message names the file (``"scene file lab.json"``).
    :param kind: the format, for the size message (``"JSON"``, ``"CSV"``).
    :raises InputFileError: missing, a folder, not a regular file, unreadable, too large, or not UTF-8.
    """
    try:
        if isinstance(path, (str, os.PathLike)) or not hasattr(path, "read_bytes"):
            data = read_capped_bytes(Path(path), where, max_bytes, kind, stream=stream, why=why)
        else:  # a package resource (importlib.resources): the library's own, small files
            data = path.read_bytes()
            if len(data) > max_bytes:
                raise _too_large(where, format_bytes(len(data)), max_bytes, kind, why)
        return data.decode("utf-8-sig")
    except FileNotFoundError:
        raise InputFileError(f"{where} does not exist") from None
    except IsADirectoryError:
        raise InputFileError(f"{where} is a folder, not a file") from None
    except PermissionError:
        raise InputFileError(f"{where} cannot be read (permission denied)") from None
    except OSError as e:
        raise InputFileError(f"{where} cannot be read: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise InputFileError(f"{where} is not UTF-8 text (byte {e.start})") from None
