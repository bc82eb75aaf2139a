"""LocalEngine: walks and queries by the C ``footfall`` command, no farm."""

import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from .errors import FootfallError
from .number import f32
from .params import check_format, check_queries, walk_params
from .rig import TEMPLATES, Rig
from .terrain_id import named_id
from .walk import Walk

__all__ = ["LocalEngine", "find_footfall", "exit_error"]

_REPO = Path(__file__).resolve().parents[3]

#: The C command's exit codes (sysexits, clients/cli/cli.h) and the codes
#: its errors get here.
EXIT_CODES = {64: "usage", 65: "exit_65", 66: "exit_66", 69: "exit_69", 70: "exit_70",
              73: "exit_73", 75: "exit_75"}

_OPTIONS = {"steps": "--steps", "frames_per_step": "--frames-per-step",
            "start_frame": "--start-frame", "fps": "--fps", "step_length": "--step-length",
            "step_height": "--step-height", "turn": "--turn", "max_turn": "--max-turn",
            "slope_adapt": "--slope-adapt", "at": "--at", "facing": "--facing", "up": "--up",
            "style": "--style", "key_tolerance": "--key-tolerance"}


def _runnable(path):
    return os.path.isfile(path) and os.access(path, os.X_OK)


def find_footfall(binary=None):
    """The C command to run: ``binary``, else $FOOTFALL_BIN, else ``footfall``
    on PATH, else <repo>/build/bin/footfall; None when there is none. A
    binary named (the argument or $FOOTFALL_BIN) is the only one looked at:
    a wrong name is not silently replaced by another build."""
    named = binary or os.environ.get("FOOTFALL_BIN")
    if named:
        return str(named) if _runnable(named) else None
    for candidate in (shutil.which("footfall"), _REPO / "build" / "bin" / "footfall"):
        if candidate and _runnable(candidate):
            return str(candidate)
    return None


def exit_error(returncode, stderr):
    """The FootfallError for a failed run of the command: its exit code's
    name and its message (the first line on stderr that is not a warning,
    without the ``footfall:`` in front)."""
    text = stderr.decode("utf-8", "replace") if isinstance(stderr, bytes) else stderr
    message = ""
    for line in text.splitlines():
        if line.startswith("footfall: warning:") or not line.strip():
            continue
        message = line
        break
    if message.startswith("footfall: "):
        message = message[len("footfall: "):]
    elif message.startswith("footfall ") and ": " in message:
        message = message.split(": ", 1)[1]  # "footfall walk: ..." (a usage error)
    if returncode < 0:
        code, message = "exit_signal", message or f"killed by signal {-returncode}"
    else:
        code = EXIT_CODES.get(returncode, f"exit_{returncode}")
    error = FootfallError(code, message or f"footfall exited with {returncode}")
    error.exit_code = returncode
    error.stderr = text
    return error


def _number(v):
    """A number as an option value the command reads back exactly."""
    return str(v) if isinstance(v, int) else repr(float(v))


class LocalEngine:
    """Walks and queries run on this machine by the C ``footfall`` command.

    The same ``walk(terrain, rig, format="json", **params)`` and
    ``query(terrain, queries)`` as ``Client``, for an artist without a farm:
    each call runs ``footfall walk`` or ``footfall query`` in a subprocess
    and returns what the Client would (the farm makes the same bytes).

    ``binary``: the command; by default $FOOTFALL_BIN, else ``footfall`` on
    PATH, else the repository's build/bin/footfall. ``timeout``: the most
    seconds a call may run (None: no limit).

    Terrain: a file's path, a ``Terrain`` or ``(points, normals)`` (written
    to a temporary binary file). Rig: as for Client. Errors are
    ``FootfallError`` with ``code`` ``usage`` (exit 64) or ``exit_N`` (65 bad
    data, 66 no input, 70 internal, 73 cannot write), the command's
    message, and ``.exit_code``, ``.stderr``.
    """

    def __init__(self, binary=None, timeout=None):
        found = find_footfall(binary)
        if found is None:
            named = binary or os.environ.get("FOOTFALL_BIN")
            raise FootfallError("unavailable", f"{named}: not an executable footfall command"
                                if named else "no footfall command found: give its path, set "
                                "$FOOTFALL_BIN, put footfall on PATH, or build it (make)")
        self.binary = found
        self.timeout = timeout

    def __repr__(self):
        return f"<footfall.LocalEngine {self.binary}>"

    def run(self, args, input=None):
        """Run ``footfall ARGS`` and return its stdout (bytes); a non-zero
        exit raises ``exit_error``."""
        result = self._run(args, input)
        if result.returncode != 0:
            raise exit_error(result.returncode, result.stderr)
        return result.stdout

    def _run(self, args, input=None):
        try:
            return subprocess.run([self.binary] + [str(a) for a in args], input=input,
                                  stdin=None if input is not None else subprocess.DEVNULL,
                                  capture_output=True, timeout=self.timeout)
        except subprocess.TimeoutExpired:
            raise FootfallError("timeout", f"footfall {args[0]} ran longer than "
                                f"{self.timeout} s") from None
        except OSError as e:
            raise FootfallError("unavailable", f"{self.binary}: {e.strerror}") from None

    @staticmethod
    def _terrain_path(terrain, directory):
        if named_id(terrain) is not None:
            raise FootfallError("bad_request", "terrain: an id names a terrain on a farm; "
                                "LocalEngine needs its file or a Terrain")
        if isinstance(terrain, (str, os.PathLike)):
            return os.fspath(terrain)
        from .terrain import Terrain  # numpy: only when a terrain is made here
        if isinstance(terrain, (tuple, list)) and len(terrain) == 2:
            terrain = Terrain.from_arrays(terrain[0], terrain[1])
        if not isinstance(terrain, Terrain):
            raise FootfallError("bad_request", "terrain: expected a Terrain, a file or (points, "
                                f"normals), not {type(terrain).__name__}")
        path = Path(directory) / "terrain.ffb"
        path.write_bytes(terrain.to_binary())
        return str(path)

    @staticmethod
    def _rig_arg(rig, directory):
        if isinstance(rig, str) and not rig.lstrip().startswith("{"):
            return rig  # a file or a template name: the command decides, as it does
        if isinstance(rig, os.PathLike):
            return os.fspath(rig)
        if isinstance(rig, (str, bytes, bytearray)):
            rig = Rig.from_json(rig)
        if not isinstance(rig, Rig):
            raise FootfallError("bad_request", f"rig: expected a Rig, a file, a template name "
                                f"({', '.join(TEMPLATES)}) or JSON text")
        path = Path(directory) / "rig.json"
        path.write_text(rig.to_json(), encoding="utf-8")
        return str(path)

    def walk_args(self, terrain, rig, format, params, directory):
        """The command line of a walk (after ``footfall``)."""
        args = ["walk", "--terrain", self._terrain_path(terrain, directory),
                "--rig", self._rig_arg(rig, directory), "--format", check_format(format)]
        for key, value in walk_params(params).items():
            if key == "path":
                path = Path(directory) / "path.json"
                path.write_text(json.dumps([list(p) for p in value]))
                args.append(f"--path={path}")
            elif isinstance(value, tuple):
                args.append(f"{_OPTIONS[key]}={','.join(_number(c) for c in value)}")
            elif isinstance(value, str):
                args.append(f"{_OPTIONS[key]}={value}")
            else:
                args.append(f"{_OPTIONS[key]}={_number(value)}")
        return args

    def walk(self, terrain, rig, format="json", **params):
        """Generate a walk with ``footfall walk``: a ``Walk`` for json, the
        output's bytes for mel, anim, csv and svg. Parameters as
        ``Client.walk``."""
        with tempfile.TemporaryDirectory(prefix="footfall-") as directory:
            output = self.run(self.walk_args(terrain, rig, format, params, directory))
        return Walk.from_json(output, "footfall walk") if format == "json" else output

    def query(self, terrain, queries):
        """Answer queries with ``footfall query``: the same answers as
        ``Client.query`` (points and normals float32, errors as
        ``{"error": {"code", "message"}}``)."""
        checked = check_queries(queries)
        lines = "".join(json.dumps({k: list(v) if isinstance(v, tuple) else v
                                    for k, v in q.items()}) + "\n" for q in checked)
        with tempfile.TemporaryDirectory(prefix="footfall-") as directory:
            result = self._run(["query", "--terrain", self._terrain_path(terrain, directory)],
                               input=lines.encode())
        out = result.stdout.decode("utf-8", "replace").splitlines()
        if result.returncode not in (0, 65) or len(out) != len(checked):
            raise exit_error(result.returncode or 70, result.stderr)
        return [_answer(line) for line in out]


def _answer(line):
    answer = json.loads(line)
    if "error" in answer:
        message = answer["error"]
        if message.startswith("line ") and ": " in message:
            message = message.split(": ", 1)[1]
        return {"error": {"code": answer.get("code", "internal"), "message": message}}
    return {"index": answer["index"], "point": tuple(f32(v) for v in answer["point"]),
            "normal": tuple(f32(v) for v in answer["normal"])}
