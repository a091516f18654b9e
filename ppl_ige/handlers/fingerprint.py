"""Stable fingerprints of a primitive call, used as cache keys.

A key names the implementation that ran and every argument it ran on, so that a plan
computed under one model is never served to a lesioned one (docs/architecture.md, "The
one idea: primitives are Pyro effects"). Arrays are hashed in place (no copy) with
XXH3-128 (the ``xxhash`` package): a key over a 16-goal plan's arrays (4.6 MB) costs about
0.1 ms (SHA-256 took 3 ms), which matters because the EKF's precomputation is looked up by
such a key every time a model scores a plan. The hash is not cryptographic: keys tell
apart the values a program computes, not values crafted to collide.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import torch
import xxhash


def fingerprint(obj) -> str:
    """A hex digest of ``obj``'s value.

    Tensors and arrays hash by dtype, shape and bytes; objects may define ``cache_key()``
    returning anything hashable by this function; dataclasses hash by their fields;
    functions and classes by their qualified name. Anything else must be a plain Python
    value (numbers, strings, tuples, lists, dicts), else ``TypeError``.
    """
    h = xxhash.xxh3_128()
    _feed(h, obj)
    return h.hexdigest()


def _feed_array(h, kind: str, a: np.ndarray) -> None:
    a = np.ascontiguousarray(a)
    h.update(f"{kind}:{a.dtype}:{tuple(a.shape)}:".encode())
    h.update(a.reshape(-1).view(np.uint8) if a.dtype != object else a.tobytes())


def _feed(h, obj) -> None:
    if obj is None or isinstance(obj, (bool, int, float, complex, str, bytes)):
        h.update(f"{type(obj).__name__}:{obj!r};".encode())
    elif isinstance(obj, torch.Tensor):
        t = obj.detach().cpu()
        _feed_array(h, f"tensor[{t.dtype}]", (t.float() if t.dtype == torch.bfloat16 else t).numpy())
    elif isinstance(obj, np.ndarray):
        _feed_array(h, "ndarray", obj)
    elif isinstance(obj, np.generic):
        _feed(h, obj.item())
    elif hasattr(obj, "cache_key") and callable(obj.cache_key):
        h.update(f"key:{type(obj).__qualname__}:".encode())
        _feed(h, obj.cache_key())
    elif dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        h.update(f"dc:{type(obj).__module__}.{type(obj).__qualname__}:".encode())
        for f in dataclasses.fields(obj):
            h.update(f.name.encode())
            _feed(h, getattr(obj, f.name))
    elif isinstance(obj, (tuple, list)):
        h.update(f"{type(obj).__name__}[{len(obj)}]".encode())
        for x in obj:
            _feed(h, x)
    elif isinstance(obj, dict):
        h.update(f"dict[{len(obj)}]".encode())
        for k in sorted(obj, key=repr):
            _feed(h, k)
            _feed(h, obj[k])
    elif callable(obj) and hasattr(obj, "__qualname__"):
        h.update(f"fn:{getattr(obj, '__module__', '')}.{obj.__qualname__};".encode())
    else:
        raise TypeError(
            f"cannot fingerprint a {type(obj).__name__}: give it a cache_key() method "
            "(or make it a dataclass) so the cache can tell its values apart"
        )
