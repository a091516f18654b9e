"""Small builders of JSON Schema fragments, so each format's schema reads as its field list.

Each fragment carries a ``"description"``: what the validation layer's message says was
expected (:func:`ppl_ige.validation.json_files.check_document`).
"""

from __future__ import annotations

__all__ = ["number", "integer", "vector", "text", "nullable", "obj", "array", "boolean", "one_of_values"]


def number(minimum=None, maximum=None, *, above=None, unit: str = "", what: str = "a number") -> dict:
    """A JSON number in ``[minimum, maximum]`` (``above``: strictly greater than it)."""
    s: dict = {"type": "number"}
    bounds = []
    if above is not None:
        s["exclusiveMinimum"] = above
        bounds.append(f"> {above:g}")
    if minimum is not None:
        s["minimum"] = minimum
        bounds.append(f">= {minimum:g}")
    if maximum is not None:
        s["maximum"] = maximum
        bounds.append(f"<= {maximum:g}")
    s["description"] = " ".join([what, " and ".join(bounds), unit]).replace("  ", " ").strip()
    return s


def integer(minimum=None, maximum=None, what: str = "a whole number", why: str = "") -> dict:
    """A whole JSON number in ``[minimum, maximum]`` (``why``: the reason for the bound, for the message)."""
    s: dict = {"type": "integer"}
    if minimum is not None:
        s["minimum"] = minimum
    if maximum is not None:
        s["maximum"] = maximum
    span = (
        f" {minimum}..{maximum}"
        if minimum is not None and maximum is not None
        else (f" >= {minimum}" if minimum is not None else "")
    )
    s["description"] = what + span + (f" ({why})" if why else "")
    return s


def vector(n: int, item: dict | None = None, what: str | None = None) -> dict:
    """A list of exactly ``n`` items (numbers by default)."""
    item = item or number()
    return {
        "type": "array",
        "items": item,
        "minItems": n,
        "maxItems": n,
        "description": what or f"a list of {n} numbers",
    }


def array(item: dict, min_items: int = 0, max_items: int | None = None, what: str = "a list") -> dict:
    """A list of ``min_items``..``max_items`` items."""
    s = {"type": "array", "items": item, "minItems": min_items, "description": what}
    if max_items is not None:
        s["maxItems"] = max_items
    return s


def text(max_length: int = 200, what: str = "text") -> dict:
    """A JSON string of at most ``max_length`` characters."""
    return {
        "type": "string",
        "maxLength": max_length,
        "description": f"{what} (at most {max_length} characters)",
    }


def boolean(what: str = "true or false") -> dict:
    return {"type": "boolean", "description": what}


def one_of_values(values, what: str | None = None) -> dict:
    """One of ``values``."""
    return {"enum": list(values), "description": what or f"one of {list(values)}"}


def nullable(fragment: dict) -> dict:
    """``fragment`` or null."""
    return {"anyOf": [{"type": "null"}, fragment], "description": f"null or {fragment['description']}"}


def obj(properties: dict, required=(), what: str = "an object") -> dict:
    """An object with exactly the keys of ``properties`` (``required`` ones must be present)."""
    return {
        "type": "object",
        "properties": properties,
        "required": list(required),
        "additionalProperties": False,
        "description": what,
    }
