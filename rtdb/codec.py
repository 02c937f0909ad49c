"""The one value codec of rtcosim's signal stores, and exact tick times.

A published signal lives in one 8-byte word: a float64 (store 0: Float32/Float64/Real)
or an int64 (store 1: every integer type, Boolean, Enumeration). UInt64 values above
2**63 - 1 are stored wrapped (two's complement); that wrap is written here once.

A String (store 2) lives in ``STR_WORDS`` consecutive words of the int64 store, from its
slot on: its UTF-8 bytes, NUL-terminated and zero-filled, so at most ``STR_MAX_BYTES``
(255) bytes. A longer value, or one holding a NUL character, is refused with a
one-line error (never cut short). The forced flag of a String is its first word's.

    encode_str(sig, text)             text -> STR_WORDS int64 words (refuses over-long text)
    decode_str(words)                 STR_WORDS words -> text

    decode(sig, f64_or_i64_word)      stored word -> typed Python value
    encode_word(sig, value)           typed value (or text) -> the int64 bit pattern of the word
    word_value(sig, raw)              the int64 bit pattern of a word -> typed value
    parse(sig, text)                  "0.3", "true", "0x10", "50 km/h" is not here (no units) -> typed value

Times: tick n is at t0 + n*h. ``tick_time`` computes it exactly from the decimal
forms of t0 and h (their shortest round-trip text), so h = 0.001 and n = 1200 give
1.2, not 1.2000000000000002 (libcosim keeps int64 nanoseconds; this is exact for any
step written in decimal, nanoseconds included).
"""
from __future__ import annotations

import math
import struct
from fractions import Fraction
from functools import lru_cache

import numpy as np

from rtdb.errors import RtdbError

__all__ = ["STORE_F64", "STORE_I64", "STORE_STR", "decode", "encode_word", "word_value", "parse", "wrap_u64",
           "tick_time", "format_time", "INTEGER_RANGES", "STR_WORDS", "STR_MAX_BYTES", "encode_str", "decode_str",
           "csv_text_cell"]

STORE_F64, STORE_I64, STORE_STR = 0, 1, 2
#: int64 words per String value (tickloop.h TL_STR_WORDS; checked at load)
STR_WORDS = 32
STR_MAX_BYTES = 8 * STR_WORDS - 1  # one byte for the terminating NUL

INTEGER_RANGES = {
    "Int8": (-2**7, 2**7 - 1), "UInt8": (0, 2**8 - 1), "Int16": (-2**15, 2**15 - 1), "UInt16": (0, 2**16 - 1),
    "Int32": (-2**31, 2**31 - 1), "UInt32": (0, 2**32 - 1), "Int64": (-2**63, 2**63 - 1), "UInt64": (0, 2**64 - 1),
    "Integer": (-2**31, 2**31 - 1), "Enumeration": (-2**31, 2**31 - 1), "Boolean": (0, 1),
}
_TRUE = ("true", "1", "on", "yes")
_FALSE = ("false", "0", "off", "no")


def wrap_u64(v: int) -> int:
    """An integer in [-2**63, 2**64) as the int64 word that stores it."""
    return v - 2**64 if v >= 2**63 else v


def encode_str(sig, value) -> np.ndarray:
    """The STR_WORDS int64 words that store the text ``value``; one-line RtdbError when it
    does not fit (more than STR_MAX_BYTES bytes of UTF-8) or holds a NUL character."""
    if not isinstance(value, str):
        raise RtdbError(f"{sig.name}: a String signal takes text, not {type(value).__name__} {value!r}")
    raw = value.encode("utf-8", errors="surrogatepass")
    if b"\0" in raw:
        raise RtdbError(f"{sig.name}: a String value may not hold a NUL character")
    if len(raw) > STR_MAX_BYTES:
        raise RtdbError(f"{sig.name}: the text is {len(raw)} bytes of UTF-8; a String signal holds at most "
                        f"{STR_MAX_BYTES} bytes")
    buf = bytearray(8 * STR_WORDS)
    buf[:len(raw)] = raw
    return np.frombuffer(bytes(buf), dtype="<i8").copy()


def decode_str(words) -> str:
    """The text stored in STR_WORDS int64 words (up to the first NUL)."""
    raw = np.ascontiguousarray(words, dtype="<i8").tobytes()
    end = raw.find(b"\0")
    return raw[:end if end >= 0 else len(raw)].decode("utf-8", errors="replace")


def csv_text_cell(text: str) -> str:
    """A String value as one CSV cell, the same in every CSV rtcosim writes: quoted when it is
    empty, has a comma, a quote, a line break or blanks at an end (quotes doubled)."""
    if text and not any(c in text for c in ',"\r\n') and text.strip() == text:
        return text
    return '"' + text.replace('"', '""') + '"'


def decode(sig, word) -> object:
    """The typed value of a stored word (a numpy scalar or int/float); for a String, its
    STR_WORDS words."""
    if sig.store == STORE_F64:
        return float(word)
    if sig.store == STORE_STR:
        return decode_str(word)
    if sig.store != STORE_I64:
        raise RtdbError(f"'{sig.name}': store {sig.store} is unknown to this rtcosim version")
    raw = int(word)
    if sig.type == "Boolean":
        return bool(raw)
    if sig.type == "UInt64" and raw < 0:
        return raw + 2**64
    return raw


def word_value(sig, raw: int) -> object:
    """The typed value whose word has the int64 bit pattern ``raw`` (queue and event entries)."""
    if sig.store == STORE_F64:
        return struct.unpack("<d", struct.pack("<q", raw))[0]
    return decode(sig, raw)


def parse(sig, value) -> object:
    """A value for ``sig`` from a Python value or its text; one-line RtdbError if it is not one."""
    if sig.store == STORE_F64:
        if isinstance(value, bool):
            return float(value)
        try:
            v = float(value.strip() if isinstance(value, str) else value)
        except (TypeError, ValueError, OverflowError):
            raise RtdbError(f"{sig.name}: {value!r} is not a number") from None
        if not math.isfinite(v):
            # an FMU fed inf or NaN usually dies a tick later, inside the supplier's code
            raise RtdbError(f"{sig.name}: {value!r} is not a finite number; give a finite value")
        return v
    if sig.store == STORE_STR:
        encode_str(sig, value)  # the checks: text that fits
        return value
    if sig.store != STORE_I64:
        raise RtdbError(f"{sig.name}: {sig.type} signals cannot be written while running")
    if isinstance(value, str):
        low = value.strip().lower()
        if sig.type == "Boolean":
            if low in _TRUE + _FALSE:
                return low in _TRUE
            raise RtdbError(f"{sig.name}: {value!r} is not a Boolean; give true/false or 1/0")
        try:
            value = int(low, 0)
        except ValueError:
            try:
                f = float(low)
            except (ValueError, OverflowError):
                raise RtdbError(f"{sig.name}: {value!r} is not a {sig.type}") from None
            if not math.isfinite(f) or not f.is_integer():
                raise RtdbError(f"{sig.name}: {value!r} is not an integer") from None
            value = int(f)
    elif isinstance(value, float):
        if not math.isfinite(value) or not value.is_integer():
            raise RtdbError(f"{sig.name}: {value!r} is not an integer") from None
        value = int(value)
    try:
        v = int(value)
    except (TypeError, ValueError):
        raise RtdbError(f"{sig.name}: {value!r} is not a {sig.type}") from None
    lo, hi = INTEGER_RANGES.get(sig.type, (-2**63, 2**64 - 1))
    if not lo <= v <= hi:
        raise RtdbError(f"{sig.name}: {value} is out of range for {sig.type} ({lo} to {hi})")
    return bool(v) if sig.type == "Boolean" else v


def encode_word(sig, value) -> int:
    """The int64 bit pattern of the word that stores ``value`` (parsed as ``parse`` does)."""
    v = parse(sig, value)
    if sig.store == STORE_F64:
        return struct.unpack("<q", struct.pack("<d", v))[0]
    return wrap_u64(int(v))


@lru_cache(maxsize=64)
def _ratio(t0: float, h: float) -> tuple[int, int, int]:
    """(a, b, d) with t0 + n*h == (a + n*b) / d exactly, from the shortest text of t0 and h."""
    e0, eh = Fraction(repr(t0)), Fraction(repr(h))
    d = math.lcm(e0.denominator, eh.denominator)
    return e0.numerator * (d // e0.denominator), eh.numerator * (d // eh.denominator), d


def tick_time(t0: float, h: float, n: int) -> float:
    """t0 + n*h, computed exactly from the shortest text of t0 and h and rounded once to
    the nearest float (int / int is correctly rounded)."""
    a, b, d = _ratio(float(t0), float(h))
    return (a + int(n) * b) / d


def format_time(t0: float, h: float, n: int) -> str:
    """The time of tick n as text, without float noise (``repr`` of ``tick_time``)."""
    return repr(tick_time(t0, h, n))
