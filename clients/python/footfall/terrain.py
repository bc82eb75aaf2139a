"""Terrains: a cloud of surface samples, point + normal (docs/terrain-format.md).

``Terrain`` holds the samples exactly as the engine stores them: float32,
normals normalised when they are not unit to within 1e-6, ``-0`` stored as
``0``. Its ``id`` is the engine's content id (BLAKE2b-256 of the canonical
binary form), so a terrain read here, one read by ``footfall`` and one in a
farm's store that have the same id are the same samples.

Both file formats are read with the engine's rules and messages: ASCII (six
numbers a line, ``#`` comments, CRLF, a BOM, lines of at most 1024 bytes,
numbers as C's strtod reads them) and binary (``FFTB`` version 1, every
length checked before anything is allocated, the checksum verified).

Samples are checked and converted a block at a time, and a binary file is
read, an id hashed, a binary file written and an upload's chunk made from
blocks too: a terrain costs its float32 samples (24 bytes each) and a few
megabytes more, never its file again on top.
"""

import hashlib
import io
import math
import os
import re
import stat
import struct
import sys
from array import array

import numpy as np

from .errors import FootfallError
from .files import write_file
from .number import format_number
from .strtod import PLAIN_CHARS, parse_c_double
from .terrain_id import is_terrain_id

__all__ = ["Terrain", "DEFAULT_MAX_POINTS", "COORD_LIMIT", "is_terrain_id"]

DEFAULT_MAX_POINTS = 50_000_000
COORD_LIMIT = 1e9
LINE_MAX = 1024
MAGIC = b"FFTB"
HEADER_SIZE = 16
RECORD_SIZE = 24
CHECKSUM_SIZE = 32
_UNIT_TOLERANCE = 1e-6
_NAMES = ("x", "y", "z", "nx", "ny", "nz")
_BLOCK = 1 << 16  # samples handled at a time: 65,536 x 6 doubles = 3 MiB


def _bad(message):
    return FootfallError("bad_input", message)


def _show(token):
    """A token for a message: at most 40 bytes, unprintable bytes as '?'."""
    return "".join(chr(b) if 0x20 <= b < 0x7F else "?" for b in token[:40])


# ---------------------------------------------------------------------------
# The sample rules (ff_terrain_append), one sample or all at once


def _sample_message(values):
    """What is wrong with one sample (six doubles), in the engine's words, or
    None when it is valid."""
    for i in range(3):
        v = values[i]
        if not math.isfinite(v):
            return "%s is not finite (%g)" % (_NAMES[i], v)
        if abs(v) > COORD_LIMIT:
            return "%s %g is beyond the coordinate limit of +/-%g" % (_NAMES[i], v, COORD_LIMIT)
    for i in range(3, 6):
        if not math.isfinite(values[i]):
            return "normal %s is not finite (%g)" % (_NAMES[i], values[i])
    largest = max(abs(values[3]), abs(values[4]), abs(values[5]))
    if not largest > 1e-12:
        return "normal (%g %g %g) has zero length" % tuple(values[3:6])
    return None


def _canonical(points, normals):
    """Validate samples given as (N, 3) float64 arrays and return them as the
    engine stores them, float32. Raises _BadSample(index, message) for the
    first sample that breaks a rule. (Called a block at a time.)"""
    with np.errstate(all="ignore"):
        finite_p = np.isfinite(points).all(axis=1)
        in_range = (np.abs(points) <= COORD_LIMIT).all(axis=1)
        finite_n = np.isfinite(normals).all(axis=1)
        largest = np.abs(normals).max(axis=1) if len(normals) else np.zeros(0)
        ok = finite_p & in_range & finite_n & (largest > 1e-12)
        if not ok.all():
            index = int(np.argmin(ok))
            values = [float(v) for v in points[index]] + [float(v) for v in normals[index]]
            raise _BadSample(index, _sample_message(values))
        n = np.array(normals, dtype=np.float64)
        huge = largest > 1e30
        if huge.any():
            n[huge] = n[huge] * (1.0 / largest[huge])[:, None]
        # the length is judged on the float32 values that will be stored, as
        # the engine does (a normal unit to 1e-6 in float64 may not be once
        # rounded, and its canonical file would read back as another id)
        n = n.astype(np.float32).astype(np.float64)
        # the engine's order: (x*x + y*y) + z*z, then a scale by 1 / length
        length = np.sqrt((n[:, 0] * n[:, 0] + n[:, 1] * n[:, 1]) + n[:, 2] * n[:, 2])
        off = np.abs(length - 1.0) > _UNIT_TOLERANCE
        if off.any():
            n[off] = n[off] * (1.0 / length[off])[:, None]
        # adding +0 makes -0 into +0: one value to every reader, and to the id
        p32 = points.astype(np.float32) + np.float32(0)
        n32 = n.astype(np.float32) + np.float32(0)
    return p32, n32


class _BadSample(Exception):
    def __init__(self, index, message):
        super().__init__(message)
        self.index = index
        self.message = message


def _canonical_all(points, normals, name):
    """Every sample of two (N, 3) arrays of any real dtype, canonical, into
    new float32 arrays, a block at a time (the float64 copies a check needs
    are a block's, not the whole terrain's)."""
    count = len(points)
    p32 = np.empty((count, 3), dtype=np.float32)
    n32 = np.empty((count, 3), dtype=np.float32)
    for start in range(0, count, _BLOCK):
        stop = min(start + _BLOCK, count)
        try:
            p32[start:stop], n32[start:stop] = _canonical(
                np.asarray(points[start:stop], dtype=np.float64),
                np.asarray(normals[start:stop], dtype=np.float64))
        except _BadSample as e:
            raise _bad(f"{name}: sample {start + e.index}: {e.message}") from None
    return p32, n32


def _header(count):
    return MAGIC + struct.pack("<HHQ", 1, 0, count)


# ---------------------------------------------------------------------------


class Terrain:
    """A terrain's samples, as the engine stores them.

    ``points`` and ``normals`` are read-only numpy float32 arrays of shape
    (N, 3) (iterate them, or index ``t.points[i]``); ``len(t)`` is N.
    ``t.point(i)`` and ``t.normal(i)`` give one sample as a tuple of Python
    floats. ``id`` is the content id; ``to_binary()`` the canonical FFTB
    bytes; ``save(path)`` writes binary for ``.ffb`` names, ASCII otherwise.
    """

    def __init__(self, points, normals):
        """Use ``Terrain.load`` or ``Terrain.from_arrays``: this takes
        already canonical float32 arrays."""
        self._points = points
        self._normals = normals
        self._points.setflags(write=False)
        self._normals.setflags(write=False)
        self._id = None

    # -- making one --------------------------------------------------------

    @classmethod
    def from_arrays(cls, points, normals, name="arrays", max_points=DEFAULT_MAX_POINTS):
        """Samples from two sequences of (x, y, z) (lists, tuples or numpy
        (N, 3) arrays), checked and canonicalised as the engine does: every
        coordinate finite and within +/-1e9, every normal finite and not
        zero, normalised when it is not already unit. Errors name ``name``
        and the sample: ``"arrays: sample 3: normal (0 0 0) has zero length"``.
        """
        try:
            p, n = _real_array(points), _real_array(normals)
        except (TypeError, ValueError) as e:
            raise _bad(f"{name}: points and normals must be sequences of 3 numbers ({e})") \
                from None
        if p.size == 0:
            p = p.reshape(0, 3)
        if n.size == 0:
            n = n.reshape(0, 3)
        for what, a in (("points", p), ("normals", n)):
            if a.ndim != 2 or a.shape[1] != 3:
                raise _bad(f"{name}: {what} must have the shape (N, 3), not {a.shape}")
        if len(p) != len(n):
            raise _bad(f"{name}: {len(p)} points but {len(n)} normals")
        if len(p) == 0:
            raise _bad(f"{name}: the terrain has no samples")
        if len(p) > max_points:
            raise _bad(f"{name}: {len(p)} samples exceed the limit of {max_points}")
        return cls(*_canonical_all(p, n, name))

    @classmethod
    def load(cls, path, max_points=DEFAULT_MAX_POINTS):
        """Read a terrain file, ASCII or binary (told apart by its first four
        bytes), ``"-"`` for standard input. Errors name the file and, for
        ASCII, the line (code ``bad_input``), or say why it could not be
        read (``io_error``)."""
        if str(path) == "-":
            data = sys.stdin.buffer.read()
            return cls._parse(data, "<stdin>", max_points, known_size=None)
        path = str(path)
        try:
            with open(path, "rb") as f:
                info = os.fstat(f.fileno())
                if stat.S_ISDIR(info.st_mode):
                    raise FootfallError("io_error", f"{path}: is a directory")
                known = info.st_size if stat.S_ISREG(info.st_mode) else None
                head = f.read(HEADER_SIZE)
                if head[:4] == MAGIC and known is not None:
                    # measured before anything is read: a lying header costs nothing
                    count = cls._binary_header(head, path, max_points, known)
                    return cls._read_records(f.read, path, head, count)
                data = head + f.read()
        except IsADirectoryError:
            raise FootfallError("io_error", f"{path}: is a directory") from None
        except OSError as e:
            raise FootfallError("io_error", f"{path}: {e.strerror}") from None
        return cls._parse(data, path, max_points, known_size=known)

    @classmethod
    def from_bytes(cls, data, name="terrain", max_points=DEFAULT_MAX_POINTS):
        """A terrain from a file's bytes held in memory (either format)."""
        if len(data) == 0:
            raise _bad(f"{name}: no samples (the input is empty)")
        return cls._parse(bytes(data), name, max_points, known_size=len(data))

    @classmethod
    def _parse(cls, data, name, max_points, known_size):
        if data[:4] == MAGIC:
            return cls._read_binary(data, name, max_points, known_size)
        return cls._read_ascii(data, name, max_points)

    # -- binary ------------------------------------------------------------

    @staticmethod
    def _binary_header(data, name, max_points, known_size):
        if len(data) < HEADER_SIZE:
            raise _bad(f"{name}: truncated binary terrain: {len(data)} of {HEADER_SIZE} "
                       "header bytes")
        version, flags, count = struct.unpack_from("<HHQ", data, 4)
        if version != 1:
            raise _bad(f"{name}: binary terrain version {version} is not supported (this build "
                       "reads version 1)")
        if flags != 0:
            raise _bad(f"{name}: binary terrain flags 0x{flags:04x} are not defined in version 1")
        if count == 0:
            raise _bad(f"{name}: the terrain has no samples")
        if count > max_points:
            raise _bad(f"{name}: {count} samples exceed the limit of {max_points}")
        if known_size is not None:
            want = HEADER_SIZE + RECORD_SIZE * count + CHECKSUM_SIZE
            if known_size != want:
                kind = "truncated" if known_size < want else "oversized"
                raise _bad(f"{name}: {kind} binary terrain: the header declares {count} samples "
                           f"({want} bytes) but the input has {known_size} bytes")
        return count

    @classmethod
    def _read_binary(cls, data, name, max_points, known_size):
        count = cls._binary_header(data, name, max_points, known_size)
        available = (len(data) - HEADER_SIZE) // RECORD_SIZE
        if available < count:
            raise _bad(f"{name}: truncated binary terrain: the header declares {count} samples "
                       f"but the data ends after {available}")
        rest = io.BytesIO(data)  # shares the bytes: read() copies a block at a time
        rest.seek(HEADER_SIZE)
        return cls._read_records(rest.read, name, data[:HEADER_SIZE], count)

    @classmethod
    def _read_records(cls, read, name, header, count):
        """The samples after a checked header, read ``read(n)`` a block at a
        time, then the checksum over the bytes as they came."""
        digest = hashlib.blake2b(header, digest_size=32)
        points = np.empty((count, 3), dtype=np.float32)
        normals = np.empty((count, 3), dtype=np.float32)
        for start in range(0, count, _BLOCK):
            stop = min(start + _BLOCK, count)
            data = read(RECORD_SIZE * (stop - start))
            if len(data) < RECORD_SIZE * (stop - start):
                raise _bad(f"{name}: truncated binary terrain: the header declares {count} "
                           f"samples but the data ends after {start + len(data) // RECORD_SIZE}")
            digest.update(data)
            records = np.frombuffer(data, dtype="<f4").reshape(-1, 6)
            try:
                points[start:stop], normals[start:stop] = _canonical(
                    records[:, :3].astype(np.float64), records[:, 3:].astype(np.float64))
            except _BadSample as e:
                raise _bad(f"{name}: sample {start + e.index}: {e.message}") from None
        stored = read(CHECKSUM_SIZE)
        if len(stored) != CHECKSUM_SIZE:
            raise _bad(f"{name}: truncated binary terrain: the checksum is missing")
        if digest.digest() != stored:
            raise _bad(f"{name}: checksum mismatch: the binary terrain is corrupt")
        if read(1):
            raise _bad(f"{name}: unexpected bytes after the checksum")
        return cls(points, normals)

    # -- ASCII -------------------------------------------------------------

    @classmethod
    def _read_ascii(cls, data, name, max_points):
        values_read = array("d")  # six doubles a sample: 48 bytes, not a list's 200
        start, number, size = 0, 0, len(data)
        while start < size:
            end = data.find(b"\n", start)
            if end < 0:
                end = size
            if end - start > LINE_MAX:
                raise _bad(f"{name}:{number + 1}: line longer than {LINE_MAX} bytes")
            line = data[start:end]
            start = end + 1
            number += 1
            if line.endswith(b"\r"):
                line = line[:-1]
            if number == 1 and line.startswith(b"\xef\xbb\xbf"):
                line = line[3:]  # a UTF-8 byte order mark, as some editors write
            values = _ascii_line(line, name, number)
            if values is None:
                continue
            message = _sample_message(values)
            if message:
                raise _bad(f"{name}:{number}: {message}")
            if len(values_read) >= 6 * max_points:
                raise _bad(f"{name}:{number}: more than {max_points} samples (the terrain limit)")
            values_read.extend(values)
        if not values_read:
            raise _bad(f"{name}: no samples (the file is empty or only comments)")
        samples = np.frombuffer(values_read, dtype=np.float64).reshape(-1, 6)
        return cls(*_canonical_all(samples[:, :3], samples[:, 3:], name))

    # -- what it holds -----------------------------------------------------

    def __len__(self):
        return len(self._points)

    def __repr__(self):
        return f"<Terrain {len(self)} samples, id {self.id[:12]}...>"

    def __eq__(self, other):
        return isinstance(other, Terrain) and self.id == other.id

    def __hash__(self):
        return hash(self.id)

    @property
    def points(self):
        """The points, a read-only (N, 3) numpy float32 array."""
        return self._points

    @property
    def normals(self):
        """The unit normals, a read-only (N, 3) numpy float32 array."""
        return self._normals

    def point(self, i):
        """Sample i's point as a tuple of Python floats."""
        return tuple(float(v) for v in self._points[i])

    def normal(self, i):
        """Sample i's normal as a tuple of Python floats."""
        return tuple(float(v) for v in self._normals[i])

    def bounds(self):
        """((min x, y, z), (max x, y, z)) of the points."""
        return (tuple(float(v) for v in self._points.min(axis=0)),
                tuple(float(v) for v in self._points.max(axis=0)))

    def _records(self, start, stop):
        """Samples start to stop as the binary file's records (little-endian
        float32, point then normal), a flat byte view."""
        records = np.empty((stop - start, 6), dtype="<f4")
        records[:, :3] = self._points[start:stop]
        records[:, 3:] = self._normals[start:stop]
        return memoryview(records).cast("B")

    def _binary_parts(self):
        """The canonical binary file in pieces: the header, blocks of
        records, the checksum (hashed as they are made)."""
        digest = hashlib.blake2b(digest_size=32)
        header = _header(len(self))
        digest.update(header)
        yield header
        for start in range(0, len(self), _BLOCK):
            block = self._records(start, min(start + _BLOCK, len(self)))
            digest.update(block)
            yield block
        if self._id is None:
            self._id = digest.hexdigest()
        yield digest.digest()

    @property
    def id(self):
        """The content id: BLAKE2b-256 of the canonical encoding, 64 hex digits."""
        if self._id is None:
            for _ in self._binary_parts():
                pass
        return self._id

    @property
    def binary_size(self):
        """The size in bytes of the canonical binary file."""
        return HEADER_SIZE + RECORD_SIZE * len(self) + CHECKSUM_SIZE

    def binary_chunk(self, offset, length):
        """Bytes ``offset`` to ``offset + length`` of the canonical binary
        file (fewer at its end), made from the samples they hold: how an
        upload sends a large terrain without making its whole file."""
        end = min(offset + length, self.binary_size)
        records_end = HEADER_SIZE + RECORD_SIZE * len(self)
        parts = []
        if offset < HEADER_SIZE:
            parts.append(_header(len(self))[offset:min(end, HEADER_SIZE)])
        low, high = max(offset, HEADER_SIZE), min(end, records_end)
        if low < high:
            first = (low - HEADER_SIZE) // RECORD_SIZE
            last = (high - HEADER_SIZE + RECORD_SIZE - 1) // RECORD_SIZE
            skip = low - HEADER_SIZE - RECORD_SIZE * first
            parts.append(self._records(first, last)[skip:skip + high - low])
        if end > records_end:
            checksum = bytes.fromhex(self.id)
            parts.append(checksum[max(offset, records_end) - records_end:end - records_end])
        return b"".join(parts)

    def to_binary(self):
        """The canonical binary file (FFTB version 1): header, records, checksum."""
        return b"".join(self._binary_parts())

    def to_ascii(self):
        """The ASCII file ``footfall terrain convert`` writes, as text."""
        count = len(self)
        lines = [f"# footfall terrain: {count} sample{'' if count == 1 else 's'}, id {self.id}\n"
                 "# x y z nx ny nz\n"]
        fmt = format_number
        for p, n in zip(self._points.tolist(), self._normals.tolist()):
            lines.append(f"{fmt(p[0])} {fmt(p[1])} {fmt(p[2])} "
                         f"{fmt(n[0])} {fmt(n[1])} {fmt(n[2])}\n")
        return "".join(lines)

    def save(self, path, format=None):
        """Write the terrain: binary when ``path`` ends in ``.ffb`` (or
        ``format="binary"``), ASCII otherwise. Written beside, then renamed,
        so a failed write never leaves half a terrain under the real name."""
        path = str(path)
        binary = format == "binary" or (format is None and path.endswith(".ffb"))
        if format not in (None, "binary", "ascii"):
            raise FootfallError("bad_input", f"format: '{format}' is not ascii or binary")
        write_file(path, self._binary_parts() if binary else [self.to_ascii().encode("ascii")])


def _ascii_line(line, name, number):
    """The six numbers of a sample line, None for a blank or comment line."""
    hash_at = line.find(b"#")
    if hash_at >= 0:
        line = line[:hash_at]
    if b"\r" in line or b"\x00" in line:
        tokens = _split_c_space(line)
    else:
        tokens = line.split()  # bytes.split: space, \t, \v, \f (and \r, \n: not here)
    if not tokens:
        return None
    values = []
    for column, token in enumerate(tokens[:6]):
        value = None
        if PLAIN_CHARS.issuperset(token) and 0 < len(token) < 64:
            try:
                value = float(token)
            except ValueError:
                value = None
        else:
            value = parse_c_double(token)
        if value is None:
            raise _bad(f"{name}:{number}: column {column + 1}: '{_show(token)}' is not a number")
        values.append(value)
    if len(tokens) != 6:
        raise _bad(f"{name}:{number}: expected 6 numbers (x y z nx ny nz), found {len(tokens)}")
    return values


def _split_c_space(line):
    """Tokens between the engine's white space (space, tab, VT, FF): a CR or
    NUL inside a line is part of a token, as it is to the engine."""
    return [t for t in re.split(rb"[ \t\x0b\x0c]+", line) if t]


def _real_array(values):
    """``values`` as a numpy array of real numbers, not copied when it
    already is one."""
    array = np.asarray(values)
    if array.dtype.kind not in "fiu":
        array = np.asarray(values, dtype=np.float64)
    return array
