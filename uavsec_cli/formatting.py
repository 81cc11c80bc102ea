"""Values as short text, for the command line and the figures: the one place they are formatted.

Three precisions, each for one purpose:

- :func:`exact`: a value the user wrote (a swept value, a position), as
  Python writes it, so ``0.1`` stays ``0.1`` (``uavsec validate``);
- :func:`cell`: a stored result, to 4 significant digits, NaN and None as
  ``-``, booleans as ``yes``/``no`` (``uavsec run``, ``uavsec show``);
- :func:`short`: a value in a label or legend, to 6 significant digits
  (``:g``; the figures and the key reference).

Lists and tuples are written ``[a, b, c]`` by each, element by element.
Nothing here imports numpy: a numpy array or scalar is recognised by its
``tolist``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence


def exact(value: object) -> str:
    """A value as written: floats by ``repr``, None (a key the case does not read) as ``-``."""
    if value is None:
        return "-"
    if isinstance(value, tuple):
        return "[" + ", ".join(exact(v) for v in value) + "]"
    return repr(value) if isinstance(value, float) else str(value)


def cell(value: object) -> str:
    """A stored value as short text: floats to 4 significant digits, NaN/None as '-'."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        items = value.tolist() if hasattr(value, "tolist") else value  # a numpy array or scalar
        if isinstance(items, list):
            return "[" + ", ".join(cell(v) for v in items) + "]"
        return cell(items)
    return str(value)


def short(value: object) -> str:
    """A value for a label: floats by ``:g`` (6 significant digits), tuples as ``[a, b]``."""
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, tuple):
        return "[" + ", ".join(short(v) for v in value) + "]"
    return str(value)


def metres(value: float) -> str:
    """A distance for a label: whole metres from 10 m up, else one decimal."""
    return f"{value:.0f} m" if value >= 10 else f"{value:.1f} m"


def metres_range(distances: Sequence[float]) -> str:
    """ "161 m", or "47–187 m" for several distances (whole metres)."""
    lo, hi = min(distances), max(distances)
    return f"{lo:.0f} m" if f"{lo:.0f}" == f"{hi:.0f}" else f"{lo:.0f}–{hi:.0f} m"


def plural(n: int, noun: str) -> str:
    """ "1 case", "3 cases"."""
    return f"{n} {noun}{'s' if n != 1 else ''}"
