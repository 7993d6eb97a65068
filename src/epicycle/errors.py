"""Exceptions and warnings raised by epicycle.

Every error caused by user input is a :class:`ConfigError` whose message is one line naming the
field, the value given and the accepted range; the command-line interface prints it and exits
with code 2.
"""


class ConfigError(ValueError):
    """Bad input: a field out of range, an impossible gear train, a malformed file."""


class SignalError(ConfigError):
    """A signal file or array that cannot be used (wrong shape, NaN, too short, ...)."""


class EpicycleWarning(UserWarning):
    """A result that is valid but that the user should look at twice."""


def check_range(field, value, lo=None, hi=None, *, lo_open=False, hi_open=False, unit=""):
    """Return ``float(value)`` or raise :class:`ConfigError` naming ``field`` and the range.

    ``lo``/``hi`` are inclusive bounds unless ``lo_open``/``hi_open``; ``None`` means unbounded.
    """
    try:
        v = float(value)
    except OverflowError:
        raise ConfigError(f"{field} = {_short(value)}: out of range{_range_text(lo, hi, lo_open, hi_open, unit)}") from None
    except (TypeError, ValueError):
        raise ConfigError(f"{field} = {_short(value)}: expected a number{_range_text(lo, hi, lo_open, hi_open, unit)}") from None
    bad = v != v or v in (float("inf"), float("-inf"))
    if lo is not None:
        bad = bad or (v <= lo if lo_open else v < lo)
    if hi is not None:
        bad = bad or (v >= hi if hi_open else v > hi)
    if bad:
        raise ConfigError(f"{field} = {_short(value)}: out of range{_range_text(lo, hi, lo_open, hi_open, unit)}")
    return v


def _short(value) -> str:
    """repr of a value, shortened for a one-line message (huge integers included)."""
    try:
        text = repr(value)
    except ValueError:                    # an int too long to print
        return "<a number too large to print>"
    return text if len(text) <= 40 else text[:37] + "..."


def check_int(field, value, lo=None, hi=None):
    """Return ``int(value)`` or raise :class:`ConfigError`; booleans and fractions are refused."""
    rng = _range_text(lo, hi, False, False, "")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{field} = {_short(value)}: expected a whole number{rng}")
    if isinstance(value, float) and (value != value or value in (float("inf"), float("-inf")) or not value.is_integer()):
        raise ConfigError(f"{field} = {_short(value)}: expected a whole number{rng}")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise ConfigError(f"{field} = {_short(value)}: out of range{rng}")
    return v


def _num(v) -> str:
    """A bound as text: whole numbers below 1e15 in full, others in %g."""
    if isinstance(v, int) and not isinstance(v, bool) and abs(v) < 10 ** 15:
        return str(v)
    return f"{v:g}"


def _range_text(lo, hi, lo_open, hi_open, unit):
    u = f" {unit}" if unit else ""
    if lo is None and hi is None:
        return ""
    if hi is None:
        return f" (accepted: {'>' if lo_open else '>='} {_num(lo)}{u})"
    if lo is None:
        return f" (accepted: {'<' if hi_open else '<='} {_num(hi)}{u})"
    left = "(" if lo_open else "["
    right = ")" if hi_open else "]"
    return f" (accepted: {left}{_num(lo)}, {_num(hi)}{right}{u})"


def caller_stacklevel() -> int:
    """The ``stacklevel`` that attributes a warning to the first caller outside the epicycle package."""
    import os
    import sys
    pkg = os.path.dirname(os.path.abspath(__file__))
    level, frame = 1, sys._getframe(1)
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(pkg + os.sep):
        frame = frame.f_back
        level += 1
    return level
