"""The long-running processes a test starts (brokers, workers, relays,
`footfall serve`), and how each ended, judged the way a supervisor would.

A process that aborts under AddressSanitizer mid-test looks, from outside,
much like one the test killed: the farm requeues its job and every count
stays clean. So no suite may stop its processes by killing them and looking
away. `Processes.stop()` stops every process still running with SIGTERM (a
stopped one is sent SIGCONT first), waits for it with a deadline, and then
fails, naming the process and quoting its log, when any process

- did not exit within the deadline (it is then killed),
- exited with a status other than 0 (or the one it was started to give),
- died of a signal the test did not send itself (SIGKILL by the test is a
  fault it injected; SIGTERM and SIGINT never are: every program here
  handles them, so a death by them is a bug), or
- left a sanitizer report (AddressSanitizer, LeakSanitizer, UBSan,
  ThreadSanitizer) in its log or, when ASAN_OPTIONS / UBSAN_OPTIONS name a
  log_path (tests/run sets one), in that path's file for its pid.

Signals sent through the Process object (`send_signal`, `kill`,
`terminate`) are recorded; a signal sent some other way (os.kill) counts as
not sent by the test, which is what an outside killer would be. A program
that is not ours (node, a browser script) is spawned with
handles_term=False: its death by the stop's own SIGTERM is then its normal
end.
"""

import os
import re
import signal
import subprocess
import time
from pathlib import Path

#: The first line of every report the sanitizers print (and valgrind's
#: error summary when it found something).
SANITIZER_REPORT = re.compile(
    r"ERROR: (?:AddressSanitizer|LeakSanitizer|UndefinedBehaviorSanitizer|MemorySanitizer)"
    r"|AddressSanitizer:DEADLYSIGNAL|WARNING: ThreadSanitizer|SUMMARY: \w+Sanitizer"
    r"|^\S+:\d+:\d+: runtime error: |ERROR SUMMARY: [1-9]", re.MULTILINE)

#: How long stop() waits for everything to exit after SIGTERM. A broker
#: drains for at most its --drain-timeout (30 s by default; the suites'
#: jobs take milliseconds), a worker finishes the job it runs; under ASan
#: on two shared cores an exit takes well under a second. A process still
#: there after this is hung on exit, which is a failure.
STOP_GRACE_S = 45.0

#: Signals a process of ours never dies of: it handles them and exits.
HANDLED = (signal.SIGTERM, signal.SIGINT)

#: How much of a log a failure quotes.
LOG_TAIL = 4000


def _log_paths(environment):
    """The log_path prefixes the sanitizer options in environment name."""
    prefixes = []
    for variable in ("ASAN_OPTIONS", "UBSAN_OPTIONS", "LSAN_OPTIONS", "TSAN_OPTIONS"):
        for option in re.split(r"[:,\s]+", environment.get(variable, "")):
            key, _, value = option.partition("=")
            if key == "log_path" and value and value not in ("stderr", "stdout"):
                prefixes.append(value)
    return prefixes


def sanitizer_reports(text):
    """Each sanitizer report's first line in text, in order."""
    return [m.group(0) for m in SANITIZER_REPORT.finditer(text)]


def describe_exit(returncode):
    if returncode is None:
        return "still running"
    if returncode < 0:
        try:
            return f"killed by {signal.Signals(-returncode).name}"
        except ValueError:
            return f"killed by signal {-returncode}"
    return f"exit {returncode}"


def judge_exit(returncode, signals_sent, expected=(0,), term_by_stop_ok=False):
    """Why this end is not an acceptable one, or None. returncode is
    Popen's (negative: the signal); signals_sent, what the test sent;
    term_by_stop_ok: a death by the stop's SIGTERM is fine (not our program)."""
    if returncode is None:
        return "still running"
    if returncode >= 0:
        if returncode in expected:
            return None
        return f"{describe_exit(returncode)}, expected {' or '.join(map(str, expected))}"
    sig = -returncode
    if term_by_stop_ok and sig == signal.SIGTERM:
        return None
    if sig in signals_sent and sig not in HANDLED:
        return None  # the fault the test injected
    if sig in HANDLED:
        return f"{describe_exit(returncode)}: it should have handled it and exited"
    return f"{describe_exit(returncode)}, which the test did not send"


class Process(subprocess.Popen):
    """subprocess.Popen that remembers the signals sent through it, and
    where its output went (stdout and stderr both go to log_path)."""

    def __init__(self, args, name, log_path, env=None, expected=(0,), handles_term=True,
                 **kwargs):
        self.name = name
        self.log_path = Path(log_path)
        self.signals_sent = set()
        self.expected = tuple(expected)
        self.handles_term = handles_term
        self.stopped_by_term = False   # stop() sent it SIGTERM
        self.environment = dict(os.environ if env is None else env)
        self._log = open(self.log_path, "ab")
        # stdout may be asked for (a pipe the test reads); stderr always logs
        stdout = kwargs.pop("stdout", self._log)
        try:
            super().__init__(args, stdout=stdout,
                             stderr=subprocess.STDOUT if stdout is self._log else self._log,
                             env=env, **kwargs)
        except BaseException:
            self._log.close()
            raise

    def send_signal(self, sig):
        self.signals_sent.add(int(sig))
        super().send_signal(sig)

    def close_log(self):
        if not self._log.closed:
            self._log.close()

    def log(self):
        try:
            return self.log_path.read_text(errors="replace")
        except FileNotFoundError:
            return ""

    def report_files(self):
        """The sanitizers' log_path files of this process (tests/run sets
        log_path, so that no report can hide in an output nobody reads)."""
        return [Path(f"{prefix}.{self.pid}") for prefix in _log_paths(self.environment)
                if Path(f"{prefix}.{self.pid}").is_file()]

    def reports(self):
        """Every sanitizer report this process left: (where, first line)."""
        found = [(self.log_path.name, line) for line in sanitizer_reports(self.log())]
        for path in self.report_files():
            text = path.read_text(errors="replace")
            found += [(str(path), line) for line in sanitizer_reports(text)] or \
                [(str(path), text.strip().splitlines()[0] if text.strip() else "(empty)")]
        return found

    def problem(self):
        """What was wrong with how this process ended, or None."""
        why = []
        verdict = judge_exit(self.returncode, self.signals_sent, self.expected,
                             term_by_stop_ok=self.stopped_by_term and not self.handles_term)
        if verdict:
            why.append(verdict)
        for where, line in self.reports():
            why.append(f"a sanitizer report in {where}: {line}")
        if not why:
            return None
        tail = self.log()[-LOG_TAIL:]
        extra = "".join(f"\n--- {p}:\n{p.read_text(errors='replace')[-LOG_TAIL:]}"
                        for p in self.report_files())
        return (f"{self.name} (pid {self.pid}, {self.args[0] if self.args else '?'}): "
                f"{'; '.join(why)}\n--- {self.log_path}:\n{tail}{extra}")


class Processes:
    """Every long-running process of a test or fixture, each logging to
    DIRECTORY/NAME.log; stop() ends and judges them all."""

    def __init__(self, directory):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.all = []
        self.stopped = False

    def spawn(self, args, name, prefix=(), env=None, expected=(0,), handles_term=True,
              **kwargs):
        """Start args (with prefix before them, e.g. ip netns exec NS) as a
        Process logging to NAME.log. Retries for up to a minute when the
        program cannot be executed just now (another build relinking it)."""
        argv = [str(a) for a in prefix] + [str(a) for a in args]
        deadline = time.monotonic() + 60
        while True:
            try:
                process = Process(argv, name, self.directory / f"{name}.log", env=env,
                                  expected=expected, handles_term=handles_term, **kwargs)
                break
            except (PermissionError, FileNotFoundError, OSError) as e:
                if time.monotonic() > deadline:
                    raise AssertionError(f"cannot run {argv[0]}: {e}")
                time.sleep(0.2)
        self.all.append(process)
        self.stopped = False
        return process

    def log_path(self, name):
        return self.directory / f"{name}.log"

    def stop(self, grace=STOP_GRACE_S):
        """SIGTERM (after SIGCONT) to every process still running, wait for
        all of them, then raise AssertionError naming each one that ended
        badly (see the module's docstring). Safe to call twice."""
        running = [p for p in self.all if p.poll() is None]
        for p in running:
            p.stopped_by_term = True
            for sig in (signal.SIGCONT, signal.SIGTERM):
                try:
                    # not through p.send_signal: these are the stop's, not the test's
                    os.kill(p.pid, sig)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + grace
        problems = []
        for p in self.all:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.kill(p.pid, signal.SIGKILL)
                p.wait(timeout=30)
                problems.append(f"{p.name} (pid {p.pid}): still running {grace:g} s after "
                                f"SIGTERM (killed)\n--- {p.log_path}:\n{p.log()[-LOG_TAIL:]}")
                p.judged = True
        for p in self.all:
            p.close_log()
            if getattr(p, "judged", False):
                continue
            p.judged = True
            problem = p.problem()
            if problem:
                problems.append(problem)
        self.stopped = True
        if problems:
            raise AssertionError(f"{len(problems)} process(es) ended badly:\n\n" +
                                 "\n\n".join(problems))


__all__ = ["Process", "Processes", "judge_exit", "sanitizer_reports", "describe_exit",
           "STOP_GRACE_S"]
