"""The digits a number is printed with: those its error allows (issue 25)."""

from __future__ import annotations

import math

__all__ = ["UNCHECKED_DIGITS", "format_stop_time", "format_with_error"]


def format_with_error(value: float, error: float) -> str:
    """``value ± error`` with the value's digits cut where the error starts.

    The error is rounded up to one significant digit (two when it starts with 1), the value
    to the same decimal place: 4.480834 ± 3.4e-4 → ``4.4808 ± 0.0004``.
    """
    if not math.isfinite(value):
        return f"{value}"
    if not math.isfinite(error):
        return f"{value:.6g} ± inf"
    if error <= 0.0:
        return f"{value:.10g} ± 0"
    exp = math.floor(math.log10(error))
    lead = error / 10.0**exp
    if lead < 2.0:  # 1.x: keep two digits
        exp -= 1
    q = 10.0**exp
    err = math.ceil(error / q - 1e-9) * q
    decimals = max(0, -exp)
    return f"{value:.{decimals}f} ± {err:.{decimals}f}"


#: What a printed T* without an error bar keeps: four significant digits. At the adaptive
#: methods' default tolerances the tolerance part of T*'s error is 1e-5-1e-3 of T* on the
#: paper's scenes (stick-slip amplifies the local error: Example 1 at rtol 1e-6 gives 4.48399
#: against 4.48127 at 1e-8), so a fifth or sixth digit would be noise.
UNCHECKED_DIGITS = 4


def format_stop_time(value: float, error: float | None = None) -> str:
    """T* as text with the digits its error allows: ``value ± error`` when the error is known
    (:func:`format_with_error`), else :data:`UNCHECKED_DIGITS` significant digits."""
    if error is not None and math.isfinite(value):
        return format_with_error(value, error)
    return f"{value:.{UNCHECKED_DIGITS}g}" if math.isfinite(value) else f"{value}"
