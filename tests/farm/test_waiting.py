"""The farm client says what it waits for (issue 15, §2): a refused
connection is told as refused, on a terminal within a second, and `status`
gives up after one timeout. A terminal is a pty (stderr only; stdout stays a
pipe, as a script would see it)."""

import os
import pty
import select
import socket
import subprocess
import time

import pytest

from conftest import FOOTFALL, free_port, run


def unused_endpoint():
    return f"tcp://127.0.0.1:{free_port()}"


@pytest.fixture
def silent():
    """A TCP listener that accepts and never speaks: connected, no reply."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(16)
    yield f"tcp://127.0.0.1:{listener.getsockname()[1]}"
    listener.close()


def on_a_terminal(args, seconds):
    """Run footfall with stderr on a pty; (exit code, the terminal's text,
    [(seconds since start, text read)])."""
    master, slave = pty.openpty()
    started = time.monotonic()
    process = subprocess.Popen([str(FOOTFALL)] + [str(a) for a in args], stdin=subprocess.DEVNULL,
                               stdout=subprocess.PIPE, stderr=slave)
    os.close(slave)
    chunks = []
    deadline = started + seconds
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], max(0, deadline - time.monotonic()))
            if not ready:
                continue
            try:
                data = os.read(master, 4096)
            except OSError:  # the pty's other end closed: the process has ended
                break
            if not data:
                break
            chunks.append((time.monotonic() - started, data.decode("utf-8", "replace")))
        code = process.wait(timeout=max(1, deadline - time.monotonic()))
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        process.stdout.close()
        os.close(master)
    return code, "".join(text for _, text in chunks), chunks


def first_time(chunks, text):
    """When text had first appeared on the terminal, or None."""
    seen = ""
    for at, chunk in chunks:
        seen += chunk
        if text in seen:
            return at
    return None


def test_a_refused_connection_is_told_as_refused_after_one_attempt():
    endpoint = unused_endpoint()
    started = time.monotonic()
    result = run(["status", "--server", endpoint, "--timeout", 2, "--retries", 5], check=False)
    took = time.monotonic() - started
    err = result.stderr.decode()
    assert result.returncode == 69, err
    assert f"{endpoint} refused the connection" in err and "attempt 1 of 6" in err, err
    assert "no reply" not in err
    # refused throughout the first attempt: no second one (6 would be 12 s)
    assert 2 <= took < 5, took
    assert "waiting for" not in err  # not a terminal: nothing but the error


def test_a_walk_on_a_refused_endpoint_fails_as_refused(terrains):
    endpoint = unused_endpoint()
    result = run(["walk", "--terrain", terrains["small"], "--rig", "biped", "--steps", 2, "--server", endpoint,
                  "--timeout", 1], check=False)
    assert result.returncode == 69
    assert b"refused the connection" in result.stderr


def test_on_a_terminal_the_refusal_shows_within_a_second():
    endpoint = unused_endpoint()
    code, text, chunks = on_a_terminal(["status", "--server", endpoint, "--timeout", 3], 15)
    assert code == 69, text
    shown = first_time(chunks, "connection refused")
    assert shown is not None and shown < 1.0, (shown, text)
    assert f"waiting for {endpoint} (footfall.status): attempt 1 of 1" in text, text
    # the status line is cleared before the error is written
    assert "\x1b[K" in text and text.rstrip().endswith("address and port?"), text


def test_status_gives_up_after_one_timeout_on_a_silent_peer(silent):
    started = time.monotonic()
    result = run(["status", "--server", silent, "--timeout", 1], check=False)
    took = time.monotonic() - started
    assert result.returncode == 69
    assert b"after 1 attempt of 1 s" in result.stderr, result.stderr
    assert 1 <= took < 3, took


def test_retries_still_apply_to_other_commands_on_a_silent_peer(silent, terrains):
    started = time.monotonic()
    result = run(["upload", terrains["small"], "--server", silent, "--timeout", 0.5], check=False)
    assert result.returncode == 69
    assert b"after 3 attempts of 0.5 s each" in result.stderr, result.stderr
    assert time.monotonic() - started >= 1.5


def test_on_a_terminal_a_silent_peer_is_connected_with_no_reply(silent):
    code, text, chunks = on_a_terminal(["status", "--server", silent, "--timeout", 2,
                                        "--retries", 1], 20)
    assert code == 69, text
    assert first_time(chunks, "connected, no reply yet") < 1.0, text
    assert "attempt 2 of 2" in text, text


def test_a_reply_in_time_leaves_the_terminal_clean(farm):
    farm.start_broker()
    code, text, _ = on_a_terminal(["status", "--server", farm.endpoint], 20)
    assert code == 0
    assert "waiting for" not in text, text  # answered well within 250 ms
