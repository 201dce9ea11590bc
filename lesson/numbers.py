"""Numbers as text: the one formatter for readouts, tables, Hit's repr and the checks' messages.

`fmt(x)` takes a number or a vector (anything numpy can iterate) and says it
the same way everywhere:

- "fixed" (the default): `digits` decimals, without the "-0.0000" that
  rounding leaves: readouts, `Path.table`, `Hit`'s repr, the notebooks;
  from 1e16 on (where a float64 has no digit after the point left), in
  exponent form, rather than hundreds of digits of a t of 2e280;
- "short": at most `digits` decimals, trailing zeros dropped, in exponent
  form from 1e7 on: the checks' messages, which show inputs such as 1e-4;
- "sci": one digit and `digits` more in exponent form: errors in tables.

Whatever the style, NaN is "nan", infinity "inf" or "-inf", and None (no
value, such as the error of a case without a hit) is "-".

>>> fmt([0.5, -0.00001, 2]), fmt(2.0, 6, "short"), fmt(3.9e-11, 1, "sci")
('(0.5000, 0.0000, 2.0000)', '2', '3.9e-11')
>>> fmt([float("nan"), float("-inf")]), fmt(None), fmt(2e280)
('(nan, -inf)', '-', '2.0000e+280')
"""

import math

import numpy as np

STYLES = ("fixed", "short", "sci")
FIXED_MAX = 1e16  # "fixed" turns to exponent form from here


def fmt(x, digits=4, style="fixed"):
    """A number, or a vector as "(x, y, z)", as text in `style` (see the module)."""
    if x is None:
        return "-"
    if np.ndim(x) == 0:
        return _scalar(float(x), digits, style)
    return "(" + ", ".join(fmt(v, digits, style) for v in x) + ")"


def fmt_error(e):
    """A relative error for a table: "3.9e-11"; "nan/inf" when it is not finite, "-" for None.

    A NaN result and an overflowed one both leave no digit right: the tables
    do not tell them apart.

    >>> fmt_error(3.94e-11), fmt_error(float("inf")), fmt_error(None)
    ('3.9e-11', 'nan/inf', '-')
    """
    return fmt(e, 1, "sci") if e is None or math.isfinite(e) else "nan/inf"


def _scalar(x, digits, style):
    if not math.isfinite(x):
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if style == "fixed":
        if abs(x) >= FIXED_MAX:
            return f"{x:.{digits}e}"
        s = f"{x:.{digits}f}"
        return s.lstrip("-") if float(s) == 0 else s
    if style == "short":
        if abs(x) < 1e7 or x == 0:
            return np.format_float_positional(x, precision=digits, unique=True, trim="-")
        return f"{x:.{digits}e}"
    if style == "sci":
        return f"{x:.{digits}e}"
    raise ValueError(f"style should be one of {STYLES}, got {style!r}")
