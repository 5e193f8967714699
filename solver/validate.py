"""Validation at the boundary, in the scikit-learn manner: every value that comes
from a user (a file, a scene, the command line, an API call) is checked once,
here, and a bad one is named in the error (``StvizError: [solver] alpha must
be >= 0, got -1``).  Inside, code trusts its inputs.

Each check takes the value and `what` (the name the message gives: a key, a
parameter, "constraints[3] at") and returns the value converted (float, int,
complex ...).

>>> check_number(2, "alpha", lo=0)
2.0
>>> check_point([1, 2], "target")
(1+2j)
>>> check_int(3.0, "sample", lo=0)
3
"""
from __future__ import annotations

import math
from numbers import Integral, Real

import numpy as np

from .errors import StvizError, escape

#: Largest coordinate (metres) a position, target, offset or translation may
#: have: above every projected Earth coordinate system (UTM northings reach
#: 1e7 m, Web Mercator 2.0e7 m), where float64 still resolves 1.5e-8 m; far
#: below where squared lengths overflow (1e154).  Readers, scenes and the
#: editor refuse larger values, naming them.
MAX_COORD = 1e8
#: Largest frame number (in a file, or a timeline frame): integers are exact
#: in float64 far beyond it, and frame indices stay far from int64 overflow.
MAX_FRAME = 1e15
#: Frames per second accepted (a frame every ~17 minutes up to a megahertz).
FPS_RANGE = (1e-3, 1e6)
#: Largest distance (metres) kept between individuals or from an obstacle
#: (the collision threshold, clearance, margins).
MAX_DISTANCE = 1e3


def show(value) -> str:
    """A value as an error message shows it: short, numpy scalars as plain numbers,
    control characters (ANSI escapes, NUL) escaped."""
    value = _plain(value)
    if isinstance(value, int) and value.bit_length() > 200:
        return f"<an integer of {value.bit_length()} bits>"
    try:
        text = repr(value)
    except Exception:                       # noqa: BLE001 - a value that cannot show itself
        text = f"<{type(value).__name__}>"
    if len(text) > 80:
        text = text[:77] + "..."
    return escape(text)


def _plain(value, depth=0):
    """numpy scalars (also inside short lists, tuples, dicts and arrays) as Python ones."""
    if isinstance(value, np.generic):
        return value.item()
    if depth > 3:
        return value
    if isinstance(value, np.ndarray) and value.size <= 16:
        return _plain(value.tolist(), depth + 1)
    if isinstance(value, (list, tuple)) and len(value) <= 16:
        out = [_plain(v, depth + 1) for v in value]
        return tuple(out) if isinstance(value, tuple) else out
    if isinstance(value, dict) and len(value) <= 16:
        return {k: _plain(v, depth + 1) for k, v in value.items()}
    return value


def _is_real(v) -> bool:
    return isinstance(v, (Real, np.floating, np.integer)) and not isinstance(v, (bool, np.bool_))


def check_number(value, what, lo=None, hi=None, positive=False, integer=False):
    """A finite real number (not a bool) in [lo, hi]; > 0 with positive; an
    integral value with integer (returned as int).  Returns float or int."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 1e300:
        raise StvizError(f"{what} must be finite, got an integer of {value.bit_length()} bits")
    if not _is_real(value):
        raise StvizError(f"{what} must be a number, got {show(value)}")
    v = float(value)
    if not math.isfinite(v):
        raise StvizError(f"{what} must be finite, got {show(value)}")
    if integer and v != int(v):
        raise StvizError(f"{what} must be an integer, got {show(value)}")
    if positive and v <= 0:
        raise StvizError(f"{what} must be > 0, got {show(value)}")
    if lo is not None and v < lo:
        raise StvizError(f"{what} must be >= {lo:g}, got {show(value)}")
    if hi is not None and v > hi:
        raise StvizError(f"{what} must be <= {hi:g}, got {show(value)}")
    return int(v) if integer else v


def check_int(value, what, lo=None, hi=None) -> int:
    """An integer (an integral float such as 3.0 is accepted) in [lo, hi]."""
    return check_number(value, what, lo=lo, hi=hi, integer=True)


def check_positive(value, what) -> float:
    return check_number(value, what, positive=True)


def check_fps(value, what) -> float:
    """Frames per second: a real number (not a bool, not text), finite, > 0 and
    within FPS_RANGE.  The one check of every frame rate (Motion, scenes, the
    readers' given and found rates); `what` names it ("run.csv: fps").

    >>> check_fps(25, "fps")
    25.0
    """
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 1e300:
        raise StvizError(f"{what} must be finite, got an integer of {value.bit_length()} bits")
    if not _is_real(value):
        raise StvizError(f"{what} must be a number > 0, got {show(value)}")
    v = float(value)
    if not math.isfinite(v):
        raise StvizError(f"{what} must be finite, got {show(value)}")
    if v <= 0:
        raise StvizError(f"{what} must be > 0, got {show(value)}")
    if not FPS_RANGE[0] <= v <= FPS_RANGE[1]:
        raise StvizError(f"{what} must be between {FPS_RANGE[0]:g} and {FPS_RANGE[1]:g}, "
                         f"got {show(value)}")
    return v


def check_frame(value, what) -> int:
    """A frame number (an integer within +-MAX_FRAME)."""
    return check_int(value, what, lo=-MAX_FRAME, hi=MAX_FRAME)


def check_pair(value, what, bound=MAX_COORD) -> list:
    """A pair [x, y] of finite numbers (list, tuple or array of two), each within
    +-bound (metres: MAX_COORD)."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not (isinstance(value, (list, tuple)) and len(value) == 2):
        raise StvizError(f"{what} must be a pair [x, y], got {show(value)}")
    out = [check_number(value[0], what), check_number(value[1], what)]
    if bound is not None and max(abs(out[0]), abs(out[1])) > bound:
        raise StvizError(f"{what} must lie within +-{bound:g} (metres), got {show(value)}")
    return out


def check_point(value, what) -> complex:
    """A 2D point: a pair [x, y] or a complex number x + iy; returned complex."""
    if isinstance(value, (complex, np.complexfloating)):
        z = complex(value)
        if not (math.isfinite(z.real) and math.isfinite(z.imag)):
            raise StvizError(f"{what} must be finite, got {show(value)}")
        if max(abs(z.real), abs(z.imag)) > MAX_COORD:
            raise StvizError(f"{what} must lie within +-{MAX_COORD:g} (metres), got {show(value)}")
        return z
    x, y = check_pair(value, what)
    return complex(x, y)


def check_bool(value, what) -> bool:
    """True or false (a TOML boolean, not the string "false")."""
    if not isinstance(value, (bool, np.bool_)):
        raise StvizError(f"{what} must be true or false, got {show(value)}")
    return bool(value)


def check_str(value, what, choices=None) -> str:
    """A non-empty string, one of `choices` if given."""
    if not isinstance(value, str) or not value:
        raise StvizError(f"{what} must be a non-empty string, got {show(value)}")
    if choices is not None and value not in choices:
        raise StvizError(f"{what} must be one of {', '.join(map(str, choices))}, got {show(value)}")
    return value


def check_id(value, what):
    """An individual's id: an int or a non-empty string (not a bool, list or table)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (Integral, str, np.integer)):
        raise StvizError(f"{what} must be an individual's id (an integer or a string), got {show(value)}")
    if isinstance(value, str) and not value:
        raise StvizError(f"{what} must not be empty")
    return int(value) if isinstance(value, np.integer) else value


def check_list(value, what, nonempty=False) -> list:
    if not isinstance(value, (list, tuple)):
        raise StvizError(f"{what} must be a list, got {show(value)}")
    if nonempty and not value:
        raise StvizError(f"{what} must not be empty")
    return list(value)


def check_table(value, what) -> dict:
    if not isinstance(value, dict):
        raise StvizError(f"{what} must be a table, got {show(value)}")
    return value


def check_keys(table, allowed, what, required=()) -> dict:
    """A table whose keys are all in `allowed` and hold every key of `required`."""
    check_table(table, what)
    for k in table:
        if k not in allowed:
            raise StvizError(f"{what}: unknown key {show(k)} (known: {', '.join(sorted(allowed))})")
    for k in required:
        if k not in table:
            raise StvizError(f"{what} needs {k!r}")
    return table
