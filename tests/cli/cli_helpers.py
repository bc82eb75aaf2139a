"""Helpers of the black-box tests of the `footfall` command.

The binary is FOOTFALL_BIN (default build/bin/footfall, relative to the
repository root); FOOTFALL_BIN=build/san/bin/footfall runs the same suite
under ASan + UBSan.

Every call goes through `run`, which also checks what every test needs: the
process ended by exiting (no signal, no hang), with one of the documented exit
codes, and no sanitizer report on stderr. So each test is a robustness test as
well.
"""

import functools
import hashlib
import json
import os
import struct
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
TIMEOUT = 60
EXIT_CODES = {0, 64, 65, 66, 70, 73}
SANITIZER_MARKS = ("AddressSanitizer", "LeakSanitizer", "runtime error")

EXIT_OK, EXIT_USAGE, EXIT_DATA, EXIT_NOINPUT, EXIT_INTERNAL, EXIT_CANTCREAT = 0, 64, 65, 66, 70, 73


def _binary():
    path = Path(os.environ.get("FOOTFALL_BIN", "build/bin/footfall"))
    return path if path.is_absolute() else REPO / path


FOOTFALL = _binary()


def check_outcome(args, code, stderr):
    """The invariants of every run: exited by itself with a documented code,
    and no sanitizer spoke."""
    text = stderr if isinstance(stderr, str) else stderr.decode("utf-8", "replace")
    for mark in SANITIZER_MARKS:
        assert mark not in text, f"footfall {args}: sanitizer report:\n{text}"
    assert code >= 0, f"footfall {args}: killed by signal {-code}:\n{text}"
    assert code in EXIT_CODES, f"footfall {args}: undocumented exit code {code}:\n{text}"


def run_bytes(args, input=None, cwd=None, stdout=None):
    """Run footfall with args; input is bytes. Returns (code, stdout bytes,
    stderr text). stdout may be an open file to write to instead."""
    args = [str(a) for a in args]
    result = subprocess.run(
        [str(FOOTFALL)] + args,
        input=input,
        stdout=stdout if stdout is not None else subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=cwd,
        timeout=TIMEOUT,
    )
    stderr = result.stderr.decode("utf-8", "replace")
    check_outcome(args, result.returncode, stderr)
    return result.returncode, result.stdout, stderr


def run(args, input=None, cwd=None):
    """Run footfall with args; input is text or bytes. Returns (code, stdout,
    stderr) as text."""
    if isinstance(input, str):
        input = input.encode("utf-8")
    code, out, err = run_bytes(args, input=input, cwd=cwd)
    return code, out.decode("utf-8", "replace"), err


def run_ok(args, input=None, cwd=None):
    """Run and insist on exit 0; returns stdout."""
    code, out, err = run(args, input=input, cwd=cwd)
    assert code == 0, f"footfall {args} exited {code}:\n{err}"
    return out


@functools.lru_cache(maxsize=None)
def _run_ok_cached(binary, args):
    return run_ok(list(args))


def run_ok_cached(args):
    """run_ok for a command that only writes stdout, run once per session:
    the command is deterministic (tests check that separately), so tests
    that read the same walk or template share one process, which keeps the
    suite fast under the sanitizers."""
    return _run_ok_cached(str(FOOTFALL), tuple(str(a) for a in args))


# ---------------------------------------------------------------------------
# Terrain files, as Python sees them (independent of the engine's reader)


def read_ascii_terrain(path):
    """The samples of an ASCII terrain file: a list of 6-tuples of floats."""
    samples = []
    for line in Path(path).read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            values = [float(v) for v in line.split()]
            assert len(values) == 6
            samples.append(tuple(values))
    return samples


def read_binary_terrain(path):
    """(version, flags, samples, checksum) of a binary terrain file."""
    data = Path(path).read_bytes()
    assert data[:4] == b"FFTB"
    version, flags, count = struct.unpack_from("<HHQ", data, 4)
    assert len(data) == 16 + 24 * count + 32
    samples = [struct.unpack_from("<6f", data, 16 + 24 * i) for i in range(count)]
    return version, flags, samples, data[-32:]


def binary_terrain_bytes(samples, version=1, flags=0, count=None):
    """Encode samples in the FFTB format, with a correct checksum."""
    body = b"FFTB" + struct.pack("<HHQ", version, flags, len(samples) if count is None else count)
    body += b"".join(struct.pack("<6f", *s) for s in samples)
    return body + hashlib.blake2b(body, digest_size=32).digest()


def content_id(samples):
    """The content id a terrain of these (canonical) samples must have:
    BLAKE2b-256 of the binary form without its trailer, in hex."""
    return hashlib.blake2b(binary_terrain_bytes(samples)[:-32], digest_size=32).hexdigest()


def terrain_info(path, *extra):
    return json.loads(run_ok(["terrain", "info", path, *extra]))
