"""The Python client says what it waits for, as the C one does (issue 15,
§2): an endpoint without a scheme suggests tcp://, a refused connection is
told as refused after one attempt, and `status` gives up after one timeout."""

import socket
import subprocess
import sys
import time

import pytest

from conftest import PACKAGE, free_port
from footfall import Client, FootfallError, FootfallTimeout


def python_footfall(*args):
    return subprocess.run([sys.executable, "-m", "footfall", *map(str, args)],
                          capture_output=True, timeout=60, cwd=PACKAGE)


@pytest.fixture
def silent():
    """A TCP listener that accepts and never speaks: connected, no reply."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(16)
    yield f"tcp://127.0.0.1:{listener.getsockname()[1]}"
    listener.close()


def test_an_endpoint_without_a_scheme_suggests_tcp():
    with pytest.raises(FootfallError) as caught:
        Client("localhost:5555")
    assert "did you mean tcp://localhost:5555?" in str(caught.value)
    result = python_footfall("status", "--server", "localhost:5555")
    assert result.returncode == 64
    assert b"did you mean tcp://localhost:5555?" in result.stderr


def test_a_refused_connection_is_told_after_one_attempt():
    endpoint = f"tcp://127.0.0.1:{free_port()}"
    client = Client(endpoint, timeout=1, retries=4)
    started = time.monotonic()
    with pytest.raises(FootfallTimeout) as caught:
        client.status()
    took = time.monotonic() - started
    client.close()
    assert f"{endpoint} refused the connection (attempt 1 of 5)" in str(caught.value)
    assert 1 <= took < 3, took  # one attempt, not five


def test_status_gives_up_after_one_timeout_on_a_silent_peer(silent):
    started = time.monotonic()
    result = python_footfall("status", "--server", silent, "--timeout", 1)
    took = time.monotonic() - started
    assert result.returncode == 69
    assert b"after 1 attempt of 1 s" in result.stderr, result.stderr
    assert 1 <= took < 4, took

