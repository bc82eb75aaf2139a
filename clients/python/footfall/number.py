"""Numbers as Footfall writes them: float32, shortest text that reads back.

Every number the engine writes (walk JSON, rig JSON, query answers, ASCII
terrains) goes through ``ff_format_number`` (engine/ff_number.c): the value is
rounded to float32, then written with the fewest significant digits P (found
by a bisection over 1..9, exactly as the engine searches) whose ``%.*g`` text
reads back as the same float32; for decimal exponents from -5 to 15 the same
digits are written plainly. ``-0`` is ``0`` and a non-finite value ``null``.

``format_number`` reproduces those bytes: the models' ``to_json`` use it so a
walk read from the engine's JSON writes back byte for byte. A walk's numbers
are first snapped (``snap``, the engine's ``ff_number_snap``): a float32
magnitude below ``SNAP`` (1e-12) is written as 0, as ``format_walk_number``
writes it.
"""

import math
import struct
from decimal import Decimal

__all__ = ["f32", "format_number", "format_walk_number", "snap", "FLOAT32_MAX", "SNAP"]

FLOAT32_MAX = 3.4028234663852886e38

#: The magnitude below which a walk's number is written as 0
#: (FF_NUMBER_SNAP, engine/ff_number.h; docs/walk-format.md, "Numbers").
SNAP = 1e-12

_pack = struct.Struct("<f").pack
_unpack = struct.Struct("<f").unpack
_bits_of = struct.Struct("<I").unpack


def f32(value):
    """``value`` rounded to the nearest float32, as a Python float.

    A finite value beyond float32's range becomes an infinity, as C's
    ``(float) v`` makes it.
    """
    try:
        return _unpack(_pack(value))[0]
    except OverflowError:
        return math.copysign(math.inf, value)


def _decimal_reads_back(text, lower, upper, even):
    """Exactly: does the decimal ``text`` read (as strtof reads) to the float
    whose rounding interval is [lower, upper] (ties to even)? Only asked when
    the double nearest ``text`` sits on an edge of the interval, where
    reading through a double could round twice."""
    exact = Decimal(text)
    low, high = Decimal(lower), Decimal(upper)
    above = exact > low or (exact == low and even)
    below = exact < high or (exact == high and even)
    return above and below


def _format_finite(f):
    bits = _bits_of(_pack(f))[0]
    biased = bits >> 23 & 0xFF
    fraction = bits & 0x7FFFFF
    c = fraction | 0x800000 if biased else fraction
    q = biased - 150 if biased else -149
    step = math.ldexp(1.0, q)  # the distance to the next float32 up
    magnitude = abs(f)
    # the interval of reals that round to f: half a step either side, or a
    # quarter below at a power of two, whose lower neighbour is nearer
    lower = magnitude - (step / 4 if fraction == 0 and biased > 1 else step / 2)
    upper = magnitude + step / 2
    even = (c & 1) == 0

    def reads_back(digits):
        text = "%.*g" % (digits, magnitude)
        value = float(text)
        if lower < value < upper:
            return True
        if value == lower or value == upper:
            return _decimal_reads_back(text, lower, upper, even)
        return False

    lo, hi = 1, 9
    while lo < hi:
        mid = (lo + hi) // 2
        if reads_back(mid):
            hi = mid
        else:
            lo = mid + 1
    text = "%.*g" % (lo, magnitude)
    e = text.find("e")
    if e >= 0:
        exponent = int(text[e + 1:])
        if -5 <= exponent < 16:
            text = "%.*f" % (max(lo - 1 - exponent, 0), magnitude)
    return "-" + text if bits >> 31 else text


_cache = {}
_CACHE_MAX = 1 << 20


def format_number(value):
    """The engine's text for ``value`` (any real): see the module's notes.

    >>> format_number(0.1), format_number(-0.0), format_number(1e-7)
    ('0.1', '0', '1e-07')
    """
    f = f32(value)
    text = _cache.get(f)
    if text is not None:
        return text
    if f != f or f in (math.inf, -math.inf):
        return "null"
    if f == 0.0:
        return "0"
    text = _format_finite(f)
    if len(_cache) >= _CACHE_MAX:
        _cache.clear()
    _cache[f] = text
    return text


def snap(value):
    """``value``, or 0.0 when its float32 value's magnitude is below
    ``SNAP``: a computed angle of 4.97e-17 is a rounding's remainder, not a
    value. As the engine's ``ff_number_snap``; non-finite values pass."""
    return 0.0 if abs(f32(value)) < SNAP else value


def format_walk_number(value):
    """A walk's number as the engine's walk writers write it:
    ``format_number(snap(value))``.

    >>> format_walk_number(4.97e-17), format_walk_number(2e-12)
    ('0', '2e-12')
    """
    return format_number(snap(value))
