"""Bounds on work from the memory it needs, checked before the work starts.

A command that would allocate more than :func:`memory_limit_bytes` (half the machine's physical
memory, or ``PPL_IGE_MEMORY_LIMIT``) is refused with the estimate, the limit and how the
estimate was made, instead of dying in the allocator minutes later.
"""

from __future__ import annotations

import os
import re

from .errors import LimitError

__all__ = ["memory_limit_bytes", "check_memory", "format_bytes"]

_UNITS = {"": 1, "k": 2**10, "m": 2**20, "g": 2**30, "t": 2**40}


def format_bytes(n: float) -> str:
    """``n`` bytes as ``"8.5 GiB"``."""
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} B"


def memory_limit_bytes() -> int:
    """The memory one command may plan to use: ``PPL_IGE_MEMORY_LIMIT`` (``"4GiB"``, ``"512M"``,
    bytes) where set, else half the machine's physical memory (8 GiB where it cannot be read).

    :raises LimitError: a ``PPL_IGE_MEMORY_LIMIT`` that is not a size.
    """
    text = os.environ.get("PPL_IGE_MEMORY_LIMIT", "").strip()
    if text:
        m = re.fullmatch(r"(\d+(?:\.\d+)?)\s*([kKmMgGtT]?)(?:i?[bB])?", text)
        if not m:
            raise LimitError(f"PPL_IGE_MEMORY_LIMIT must be a size like 4GiB or 512M, got {text!r}")
        return int(float(m.group(1)) * _UNITS[m.group(2).lower()])
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") // 2
    except (ValueError, OSError, AttributeError):
        return 8 * 2**30


def check_memory(option: str, count: int, bytes_each: float, what: str, fixed: float = 0.0) -> int:
    """Refuse ``count`` items of ``bytes_each`` bytes (plus ``fixed``) beyond the memory limit.

    :param option: how the message names the quantity (``"--particles"``).
    :param what: what one item holds, for the message ("a particle of 120 frames").
    :returns: the most items the limit allows.
    :raises LimitError: the estimate exceeds :func:`memory_limit_bytes`.
    """
    limit = memory_limit_bytes()
    most = max(0, int((limit - fixed) // bytes_each))
    need = fixed + count * bytes_each
    if need > limit:
        raise LimitError(
            f"{option} {count:,}: about {format_bytes(need)} of memory "
            f"({format_bytes(bytes_each)} for {what}), "
            f"more than the {format_bytes(limit)} limit (half this machine's memory, or "
            f"PPL_IGE_MEMORY_LIMIT): at most {most:,}"
        )
    return most
