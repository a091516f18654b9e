"""The one exception of the validation layer."""

from __future__ import annotations

__all__ = ["InputFileError", "LimitError"]


class InputFileError(ValueError):
    """A file (or a document read from one) that is not of its format: the message is one line
    naming the file, the field and what was expected. A ``ValueError``, so code that catches bad
    values catches it too."""


class LimitError(ValueError):
    """Work that would exceed a bound set from the memory or time it needs: the message names
    the quantity, the limit and the reason."""
