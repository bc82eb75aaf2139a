"""The suites' process supervision (tests/lib/processes.py): a process that
aborted under a sanitizer, died of a signal the test did not send, exited
non-zero or would not stop must fail the test that started it, even when
every count the test made was clean. Before it, every farm was torn down
with SIGKILL and nobody read an exit status or a log: a worker that
overflowed the heap under ASan was requeued around, and the fault suite
passed."""

import os
import signal
import time

import pytest

from conftest import CANARY, SAN
from processes import Processes, judge_exit, sanitizer_reports


@pytest.fixture
def canary():
    if not CANARY.is_file():
        pytest.fail(f"{CANARY} must be built (make test builds it)")
    return CANARY


def ready(process, seconds=20):
    deadline = time.monotonic() + seconds
    while "canary ready" not in process.log():
        assert process.poll() is None, process.log()
        assert time.monotonic() < deadline, "the canary never said it was ready"
        time.sleep(0.02)


def stop_fails(processes, *needles):
    with pytest.raises(AssertionError) as e:
        processes.stop()
    for needle in needles:
        assert needle in str(e.value), str(e.value)
    return str(e.value)


def test_a_process_that_handles_sigterm_and_exits_0_passes(canary, tmp_path):
    processes = Processes(tmp_path)
    p = processes.spawn([canary, "serve"], "good")
    ready(p)
    processes.stop()
    assert p.returncode == 0


def test_a_heap_overflow_under_asan_fails_the_stop_naming_the_report(canary, tmp_path):
    processes = Processes(tmp_path)
    p = processes.spawn([canary, "overflow", 0], "overflowing-worker")
    p.wait(timeout=30)
    text = stop_fails(processes, "overflowing-worker", "exit 1, expected 0",
                      "ERROR: AddressSanitizer: heap-buffer-overflow")
    assert "a sanitizer report in overflowing-worker.log" in text


def test_undefined_behaviour_fails_the_stop(canary, tmp_path):
    processes = Processes(tmp_path)
    processes.spawn([canary, "ubsan", 0], "ub").wait(timeout=30)
    stop_fails(processes, "runtime error: signed integer overflow")


def test_a_leak_at_exit_fails_though_the_exit_status_is_the_reports(canary, tmp_path):
    processes = Processes(tmp_path)
    p = processes.spawn([canary, "leak-on-term"], "leaky",
                        env=dict(os.environ, ASAN_OPTIONS="detect_leaks=1"))
    ready(p)
    stop_fails(processes, "ERROR: LeakSanitizer: detected memory leaks")


def test_a_report_sent_to_a_log_path_is_found_there(canary, tmp_path):
    """tests/run sends the sanitizers' reports to files (log_path); the
    supervision reads the file of each process's pid."""
    processes = Processes(tmp_path)
    env = dict(os.environ, ASAN_OPTIONS=f"detect_leaks=1:log_path={tmp_path}/reports/asan")
    (tmp_path / "reports").mkdir()
    p = processes.spawn([canary, "overflow", 0], "quiet", env=env)
    p.wait(timeout=30)
    assert "AddressSanitizer" not in p.log()   # nothing in its own log
    stop_fails(processes, f"reports/asan.{p.pid}", "heap-buffer-overflow")


def test_a_non_zero_exit_on_sigterm_fails(canary, tmp_path):
    processes = Processes(tmp_path)
    ready(processes.spawn([canary, "exit-on-term", 3], "unclean"))
    stop_fails(processes, "unclean", "exit 3, expected 0")


def test_an_expected_exit_status_passes(canary, tmp_path):
    processes = Processes(tmp_path)
    ready(processes.spawn([canary, "exit-on-term", 69], "refused", expected=(69,)))
    processes.stop()


def test_a_process_that_ignores_sigterm_is_killed_and_fails(canary, tmp_path):
    processes = Processes(tmp_path)
    ready(processes.spawn([canary, "ignore-term"], "stubborn"))
    with pytest.raises(AssertionError) as e:
        processes.stop(grace=1)
    assert "stubborn" in str(e.value) and "still running 1 s after SIGTERM (killed)" in str(e.value)
    processes.stop()   # judged once: a second stop finds nothing new


def test_a_sigkill_the_test_sent_passes_and_one_from_outside_fails(canary, tmp_path):
    processes = Processes(tmp_path)
    injected = processes.spawn([canary, "serve"], "injected")
    outside = processes.spawn([canary, "serve"], "oom-killed")
    ready(injected)
    ready(outside)
    injected.kill()                        # the fault the test injects
    os.kill(outside.pid, signal.SIGKILL)   # as the OOM killer would
    injected.wait(timeout=10)
    outside.wait(timeout=10)
    text = stop_fails(processes, "oom-killed", "killed by SIGKILL, which the test did not send")
    assert "injected (pid" not in text


def test_death_by_sigterm_is_a_failure_for_our_programs_only(tmp_path):
    processes = Processes(tmp_path)
    sleeper = processes.spawn(["sleep", "60"], "not-ours", handles_term=False)
    processes.stop()
    assert sleeper.returncode == -signal.SIGTERM
    processes = Processes(tmp_path)
    processes.spawn(["sleep", "60"], "ours")
    stop_fails(processes, "killed by SIGTERM: it should have handled it")


def test_a_stopped_process_is_continued_then_stopped(canary, tmp_path):
    processes = Processes(tmp_path)
    p = processes.spawn([canary, "serve"], "paused")
    ready(p)
    p.send_signal(signal.SIGSTOP)
    processes.stop()
    assert p.returncode == 0


@pytest.mark.parametrize("code, sent, expected, verdict", [
    (0, set(), (0,), None),
    (1, set(), (0,), "exit 1, expected 0"),
    (-9, {9}, (0,), None),
    (-9, set(), (0,), "killed by SIGKILL, which the test did not send"),
    (-15, {15}, (0,), "killed by SIGTERM: it should have handled it and exited"),
    (-6, set(), (0,), "killed by SIGABRT, which the test did not send"),
    (64, set(), (64,), None),
    (None, set(), (0,), "still running"),
])
def test_judge_exit(code, sent, expected, verdict):
    assert judge_exit(code, sent, expected) == verdict


def test_the_report_patterns():
    assert sanitizer_reports("==1==ERROR: AddressSanitizer: heap-use-after-free on x\n")
    assert sanitizer_reports("a.c:3:9: runtime error: shift exponent 40\n")
    assert sanitizer_reports("WARNING: ThreadSanitizer: data race (pid=3)\n")
    assert sanitizer_reports("==7== ERROR SUMMARY: 2 errors from 2 contexts\n")
    assert not sanitizer_reports("==7== ERROR SUMMARY: 0 errors from 0 contexts\n")
    assert not sanitizer_reports("job x: footfall.walk: internal: the runtime error count\n")


# ---------------------------------------------------------------------------
# On a real farm (the fault and load suites' Farm)


@pytest.fixture
def farm(tmp_path):
    from farmkit import Farm
    f = Farm(tmp_path / "farm", heartbeat=100, liveness=3)
    yield f
    try:
        f.stop()
    except AssertionError:
        pass   # each test below judges its own stop


def started(farm, workers=2):
    farm.start_broker()
    made = [farm.start_worker(1) for _ in range(workers)]
    farm.wait_for_workers(workers)
    return made


def test_a_real_farm_stops_clean_and_passes(farm):
    workers = started(farm)
    farm.stop()
    assert [w.returncode for w in workers] == [0, 0] and farm.broker.returncode == 0
    assert "stopped" in farm.read(farm.broker_log)


def test_a_worker_the_test_killed_passes_and_one_that_died_alone_fails(farm):
    killed, dead = started(farm)
    killed.kill()                          # the fault injected
    os.kill(dead.pid, signal.SIGABRT)      # as an abort() inside the worker would end it
    killed.wait(timeout=10)
    dead.wait(timeout=10)
    with pytest.raises(AssertionError) as e:
        farm.stop()
    assert "killed by SIGABRT, which the test did not send" in str(e.value)
    assert str(e.value).count("ended badly") == 1 and "1 process(es)" in str(e.value)


def test_an_asan_abort_among_the_farms_processes_fails_its_stop(farm, canary):
    """The finding: a process of the farm that aborted under ASan while the
    others carried on. The fault suites' teardown used to kill and look away."""
    started(farm)
    asan, _ = farm.spawn_other([canary, "overflow", 50], "worker-asan")
    asan.wait(timeout=30)   # it died mid-test, as such a worker would
    with pytest.raises(AssertionError) as e:
        farm.stop()
    assert "worker-asan" in str(e.value) and "heap-buffer-overflow" in str(e.value)
    assert farm.broker.returncode == 0   # the rest of the farm ended well


def test_the_san_builds_are_what_the_farm_runs():
    from farmkit import BROKER
    assert BROKER.parent.resolve() == SAN.resolve(), (BROKER, SAN)
