"""Numbers for people: three significant figures, a unit, no exponent noise."""
from __future__ import annotations

import html
import math


def sig(x, digits: int = 3, strip: bool = True) -> str:
    """`x` to at most `digits` significant figures as plain text: 0.141, 1.16,
    16.1, 132, 0.45 (trailing zeros dropped unless strip=False: 0.450, 1.00);
    integers as they are; tiny values as 1.23e-13; '-' for None / NaN."""
    if x is None or isinstance(x, bool):
        return "-" if x is None else str(x)
    if isinstance(x, int):
        return str(x)
    x = float(x)
    if math.isnan(x):
        return "-"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if x == 0:
        return "0"
    r = float(f"{x:.{digits}g}")                 # rounded first: 9.996 -> 10.0
    e = math.floor(math.log10(abs(r)))
    if e < -4:
        m, ex = f"{r:.{digits - 1}e}".split("e")
        m = m.rstrip("0").rstrip(".") if "." in m and strip else m
        return f"{m}e{int(ex)}"
    if e >= digits - 1:
        return str(int(round(r)))
    out = f"{r:.{digits - 1 - e}f}"
    return out.rstrip("0").rstrip(".") if strip and "." in out else out


def num(x, unit: str = "", digits: int = 3) -> str:
    """HTML: a measured number to `digits` significant figures (trailing zeros
    kept: 1.00), a minus sign, an exponent as x 10^n, and its unit."""
    s = sig(x, digits, strip=False)
    if "e" in s and s not in ("inf", "-inf"):
        m, e = s.split("e")
        s = f"{m}&thinsp;&times;&thinsp;10<sup>{int(e)}</sup>"
    s = s.replace("-", "&minus;") if s != "-" else "&ndash;"
    return f"{s}&nbsp;{html.escape(unit)}" if unit and s != "&ndash;" else s


def pair(p, unit: str = "m") -> str:
    """Plain text (x, y) with a unit: (0, 5) m, (1.95, −2.83) m."""
    return f"({sig(p[0])}, {sig(p[1])}) {unit}".replace("-", "−").rstrip()


def seconds(t) -> str:
    return f"{sig(t)} s"
