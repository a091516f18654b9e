"""Reading an input file as text, with one-line errors: what the JSON and CSV readers share."""

from __future__ import annotations

from pathlib import Path

from .errors import InputFileError
from .limits import format_bytes

__all__ = ["read_text"]


def read_text(path, where: str, max_bytes: int, kind: str) -> str:
    """The UTF-8 text of ``path`` (a path, or a package resource with ``read_bytes``; a leading
    byte-order mark dropped), refused before it is read when larger than ``max_bytes``.

    :param where: how the message names the file (``"scene file lab.json"``).
    :param kind: the format, for the size message (``"JSON"``, ``"CSV"``).
    :raises InputFileError: missing, a folder, unreadable, too large, or not UTF-8.
    """
    try:
        size = path.stat().st_size if isinstance(path, Path) else None
        if size is not None and size > max_bytes:
            raise InputFileError(f"{where}: {format_bytes(size)}, more than the {format_bytes(max_bytes)} "
                                 f"a {kind} input may have")
        return path.read_bytes().decode("utf-8-sig")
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
