"""``python3 -m footfall``: the footfall command for machines without the C build.

This module holds what the commands share (the option parser, which reads
options as GNU getopt_long does; the messages and exit codes of
clients/cli/cli.c; atomic output; the progress bar) and the dispatch. The
commands are in cli_walk (walk, query), cli_farm (upload, status, batch)
and here (rig template).
"""

import math
import re
import subprocess
import sys

from . import __version__
from .cli_help import PAGES
from .errors import FootfallError
from .files import write_whole
from .rig import TEMPLATES, Rig
from .strtod import parse_c_double

__all__ = ["main"]

OK, USAGE, DATA, NOINPUT, UNAVAILABLE, INTERNAL, CANTCREAT, TEMPFAIL = \
    0, 64, 65, 66, 69, 70, 73, 75


class Usage(Exception):
    """A usage error of a command: printed, then exit 64."""

    def __init__(self, command, message):
        super().__init__(message)
        self.command = command
        self.message = message


class Failed(Exception):
    """A command failed with an exit code, after saying why."""

    def __init__(self, code, message=None):
        super().__init__(message)
        self.code = code
        self.message = message


def say(message):
    sys.stderr.write(f"footfall: {message}\n")
    sys.stderr.flush()


def warn(message):
    say(f"warning: {message}")


def show_help(command, out=None):
    (out or sys.stdout).write(PAGES[command])


# ---------------------------------------------------------------------------
# "Did you mean": the C command's cli_edit_distance and cli_nearest.

#: The C command's commands, in its order (clients/cli/main.c), and help.
COMMAND_NAMES = ("walk", "query", "terrain", "rig", "upload", "status", "batch", "serve",
                 "keygen", "export", "preview", "help")


def edit_distance(a, b):
    """Damerau-Levenshtein's distance (optimal string alignment: a swap of
    two neighbours is one edit); None past 63 characters, as in C."""
    if len(a) > 63 or len(b) > 63:
        return None
    before, last = None, list(range(len(b) + 1))
    for i in range(1, len(a) + 1):
        row = [i] + [0] * len(b)
        for j in range(1, len(b) + 1):
            best = min(last[j - 1] + (a[i - 1] != b[j - 1]), last[j] + 1, row[j - 1] + 1)
            if i > 1 and j > 1 and a[i - 1] == b[j - 2] and a[i - 2] == b[j - 1]:
                best = min(best, before[j - 2] + 1)
            row[j] = best
        before, last = last, row
    return last[len(b)]


def nearest(word, names):
    """The first of names nearest word when at most a third of its letters
    (1 to 3) are wrong, else None."""
    limit = min(max(len(word) // 3, 1), 3)
    best, best_distance = None, limit + 1
    for name in names:
        d = edit_distance(word, name)
        if d is not None and d < best_distance:
            best, best_distance = name, d
    return best


def _unknown_option(command, token, long_options):
    name = token[2:].partition("=")[0] if token.startswith("--") else ""
    guess = nearest(name, long_options) if name else None
    if guess:
        raise Usage(command, f"unknown option '{token}': did you mean --{guess}?")
    raise Usage(command, f"unknown option '{token}'")


# Options, read as getopt_long reads them (permuted, --name=value, unique
# prefixes, -oVALUE), with the C command's messages.

def parse_options(command, argv, long_options, short=None):
    """``long_options``: name -> True when it takes a value. ``short``: a
    letter -> long name (``o`` -> ``output``, ``h`` -> ``help``). Returns
    ([(name, value)], [positional])."""
    short = short or {"o": "output", "h": "help"}
    found, positional = [], []
    i = 0
    while i < len(argv):
        token = argv[i]
        i += 1
        if token == "--":
            positional += argv[i:]
            break
        if token.startswith("--"):
            name, eq, value = token[2:].partition("=")
            matches = [n for n in long_options if n == name] or \
                [n for n in long_options if n.startswith(name)] if name else []
            if len(matches) != 1:
                _unknown_option(command, token, long_options)
            name = matches[0]
            if long_options[name]:
                if not eq:
                    if i >= len(argv):
                        raise Usage(command, f"{token} needs a value")
                    value = argv[i]
                    i += 1
            elif eq:
                _unknown_option(command, token, long_options)
            else:
                value = None
            found.append((name, value))
        elif token.startswith("-") and token != "-":
            letters = token[1:]
            while letters:
                letter, letters = letters[0], letters[1:]
                if letter not in short:
                    raise Usage(command, f"unknown option '{token}'")
                name = short[letter]
                if long_options.get(name):
                    if letters:
                        value, letters = letters, ""
                    elif i < len(argv):
                        value = argv[i]
                        i += 1
                    else:
                        raise Usage(command, f"{token} needs a value")
                else:
                    value = None
                found.append((name, value))
        else:
            positional.append(token)
    return found, positional


def parse_double(command, option, text):
    value = parse_c_double(text.encode("utf-8", "surrogateescape"))
    if value is None or not math.isfinite(value):
        raise Usage(command, f"{option}: '{text}' is not a finite number")
    return value


def parse_int(command, option, text, lo, hi):
    # strtoll's digits are ASCII: Python's \d would take any script's digits too
    if not re.match(r"[ \t\n\v\f\r]*[+-]?[0-9]+\Z", text) or abs(int(text)) >= 1 << 63:
        raise Usage(command, f"{option}: '{text}' is not a whole number")
    value = int(text)
    if not lo <= value <= hi:
        raise Usage(command, f"{option}: {value} is outside [{lo}, {hi}]")
    return value


def parse_vector(command, option, text):
    parts = text.split(",", 2)
    values = [parse_c_double(p.encode("utf-8", "surrogateescape")) if len(parts) == 3 else None
              for p in parts]
    if len(parts) != 3 or any(v is None or not math.isfinite(v) for v in values):
        raise Usage(command, f"{option}: '{text}' is not X,Y,Z (three finite numbers)")
    return tuple(values)


class Server:
    """--server, --timeout, --retries, --curve, --cert and --server-key, as
    every farm command takes them."""

    def __init__(self):
        self.endpoint = None
        self.timeout = 10.0
        self.retries = 2
        self.curve = False
        self.cert = None
        self.server_key = None

    def option(self, command, name, value):
        if name == "server":
            self.endpoint = value
        elif name == "timeout":
            self.timeout = parse_double(command, "--timeout", value)
            if not 0 < self.timeout <= 86400:
                raise Usage(command, "--timeout: %g is outside (0, 86400]" % self.timeout)
        elif name == "retries":
            self.retries = parse_int(command, "--retries", value, 0, 100)
        elif name == "curve":
            self.curve = True
        elif name == "cert":
            self.cert = value
        elif name == "server-key":
            self.server_key = value
        else:
            return False
        return True

    def connect(self, in_flight=32):
        from .client import Client  # zmq only for the commands that use it
        from .transport import load_curve_keys
        if not self.curve and (self.cert or self.server_key):
            raise Failed(USAGE, f"{'--cert' if self.cert else '--server-key'}: only with --curve")
        if self.curve and not (self.cert and self.server_key):
            raise Failed(USAGE, "--curve: needs " + (
                "--cert MY_CERT (footfall keygen writes one)" if not self.cert
                else "--server-key BROKER_PUBLIC_CERT"))
        if self.curve:
            try:
                load_curve_keys(self.cert, self.server_key, ("--cert", "--server-key"))
            except FootfallError as e:
                raise Failed(USAGE, e.message.replace(": ", " ", 1)) from None
        try:
            return Client(self.endpoint, timeout=self.timeout, retries=self.retries,
                          in_flight=in_flight, curve_cert=self.cert if self.curve else None,
                          server_key=self.server_key if self.curve else None)
        except FootfallError as e:
            raise Failed(USAGE, f"--server: {e.message}") from None


SERVER_OPTIONS = {"server": True, "timeout": True, "retries": True, "curve": False,
                  "cert": True, "server-key": True}


def farm_options(command, argv, options):
    """Read the command line of a command that takes ``options`` (name ->
    True when it takes a value) besides --server, --timeout, --retries and
    --help, in the order given (a bad value stops there, as in C):
    ``(server, [(name, value)] of the others, positional)``, or None when
    --help came first (its page is shown)."""
    found, positional = parse_options(command, argv, dict(SERVER_OPTIONS, help=False, **options))
    server, others = Server(), []
    for name, value in found:
        if name == "help":
            show_help(command)
            return None
        if not server.option(command, name, value):
            others.append((name, value))
    return server, others, positional


def farm_failure(error):
    """The exit code for a FootfallError, after printing its message as the
    C command does (cli_farm_fail, cli_farm_refused)."""
    if getattr(error, "remote", False):
        code = TEMPFAIL if error.code in ("busy", "shutting_down") else \
            INTERNAL if error.code == "internal" else DATA
        return Failed(code, f"the farm refused: {error.code}: {error.message}")
    if error.code == "timeout":
        return Failed(UNAVAILABLE, error.message)
    if error.code == "io_error":
        return Failed(NOINPUT, error.message)
    if error.code in ("bad_input", "bad_request", "too_large"):
        return Failed(DATA, error.message)
    return Failed(INTERNAL, error.message)


def write_output(path, data):
    """Write the bytes to path (None or "-": stdout), files whole or not at
    all (beside, then renamed); Failed(73) naming the file otherwise."""
    if path is None or path == "-":
        try:
            sys.stdout.flush()
            sys.stdout.buffer.write(data)
            sys.stdout.buffer.flush()
        except OSError as e:
            raise Failed(CANTCREAT, f"cannot write to stdout: {e.strerror}") from None
        return
    try:
        write_whole(path, [data])
    except OSError as e:
        raise Failed(CANTCREAT, f"{path}: {e.strerror}") from None


class Progress:
    """A progress bar on stderr, drawn only when stderr is a terminal."""

    def __init__(self, label):
        self.label = label
        self.enabled = sys.stderr.isatty()
        self.drawn = -1

    def update(self, fraction):
        if not self.enabled:
            return
        percent = max(0, min(100, int(fraction * 100)))
        if percent == self.drawn:
            return
        self.drawn = percent
        filled = percent * 40 // 100
        sys.stderr.write(f"\r{self.label} [{'#' * filled}{'-' * (40 - filled)}] {percent:3d}%")
        sys.stderr.flush()

    def done(self):
        if self.enabled and self.drawn >= 0:
            sys.stderr.write("\n")
        self.drawn = -1


def forward(argv):
    """Run the C footfall command with these arguments (its stdin, stdout and
    stderr are ours); its exit code, or None when there is no such command."""
    from .local import find_footfall
    binary = find_footfall()
    if binary is None:
        return None
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        return subprocess.run([binary] + list(argv)).returncode
    except OSError as e:
        raise Failed(UNAVAILABLE, f"{binary}: {e.strerror}") from None


# ---------------------------------------------------------------------------
# rig template

def cmd_rig(argv):
    if not argv or argv[0] in ("--help", "-h"):
        show_help("rig", sys.stdout if argv else sys.stderr)
        return OK if argv else USAGE
    if argv[0] != "template":
        raise Usage("rig", f"'{argv[0]}' is not a rig command (template)")
    command = "rig template"
    options, args = parse_options(command, argv[1:], {"scale": True, "output": True,
                                                      "help": False})
    scale, output = 1.0, None
    for name, value in options:
        if name == "help":
            show_help(command)
            return OK
        if name == "scale":
            scale = parse_double(command, "--scale", value)
        else:
            output = value
    if len(args) != 1:
        raise Usage(command, "expected one KIND (biped, quadruped, hexapod, spider)")
    if args[0] not in TEMPLATES:
        raise Usage(command, f"'{args[0]}' is not a template (biped, quadruped, hexapod, "
                    "spider)")
    try:
        rig = Rig.template(args[0], scale)
    except FootfallError as e:
        raise Usage(command, e.message) from None
    write_output(output, rig.to_json().encode())
    return OK


# ---------------------------------------------------------------------------

def _commands():
    from . import cli_farm, cli_walk
    return {"walk": cli_walk.cmd_walk, "query": cli_walk.cmd_query, "rig": cmd_rig,
            "upload": cli_farm.cmd_upload, "status": cli_farm.cmd_status,
            "batch": cli_farm.cmd_batch}


def run(argv):
    """Run one command line (without the program name); the exit code."""
    if not argv:
        show_help("footfall", sys.stderr)
        return USAGE
    name = argv[0]
    if name in ("--help", "-h", "help"):
        if name == "help" and len(argv) > 1:
            page = " ".join(argv[1:3])
            if page not in PAGES:
                page = page.replace("-", " ")  # help terrain-gen, as the C command
            if page in PAGES:
                show_help(page)
                return OK
            say(f"no help page for '{page}'")
            return USAGE
        show_help("footfall")
        return OK
    if name in ("--version", "version"):
        sys.stdout.write(f"footfall {__version__} (python)\n")
        return OK
    commands = _commands()
    if name not in commands:
        if name in ("terrain", "serve", "keygen"):
            code = forward(argv)
            if code is not None:
                return code
            say(f"'{name}' needs the C footfall command, and there is none here (set "
                "$FOOTFALL_BIN or put footfall on PATH)")
            return UNAVAILABLE
        guess = nearest(name, COMMAND_NAMES)
        if guess:
            sys.stderr.write(f"footfall: '{name}' is not a command: did you mean '{guess}'? Run "
                             "'footfall --help' for the list.\n")
        else:
            sys.stderr.write(f"footfall: '{name}' is not a command. Run 'footfall --help' for "
                             "the list.\n")
        return USAGE
    try:
        return commands[name](argv[1:])
    except Usage as e:
        sys.stderr.write(f"footfall {e.command}: {e.message}\nRun 'footfall {e.command} "
                         "--help' for its options.\n")
        return USAGE
    except Failed as e:
        if e.message:
            say(e.message)
        return e.code
    except FootfallError as e:
        failure = farm_failure(e)
        say(failure.message)
        return failure.code


def main(argv=None):
    """The entry point: runs the command and exits with its code. Everything
    printed must reach its destination: a full disk or a closed pipe is an
    error (73), even for --help."""
    try:
        code = run(sys.argv[1:] if argv is None else argv)
    except KeyboardInterrupt:
        sys.stderr.write("\nfootfall: interrupted\n")
        return 130
    try:
        sys.stdout.flush()
    except OSError:
        sys.stderr.write("footfall: cannot write to stdout\n")
        if code == OK:
            code = CANTCREAT
    return code
