"""--server ENDPOINT without a scheme: the error suggests tcp:// (issue 15)."""

from cli_helpers import EXIT_USAGE, run


def test_an_endpoint_without_a_scheme_suggests_tcp():
    for command in (["status"], ["upload", "nosuch.ffb"]):
        code, _, err = run(command + ["--server", "localhost:5555"])
        assert code == EXIT_USAGE, err
        assert "not a ZeroMQ endpoint (no scheme): did you mean tcp://localhost:5555?" in err, err


def test_an_endpoint_with_a_scheme_is_not_told_to_add_one():
    code, _, err = run(["status", "--server", "tcp://"])
    assert code == EXIT_USAGE, err
    assert "not a ZeroMQ endpoint" in err and "did you mean" not in err, err
