"""The Python client with CURVE (docs/security.md): Client(curve_cert=,
server_key=) and `python3 -m footfall ... --curve --cert --server-key`
against a real broker run with --curve --cert --allow. An allowed client
walks the in-process bytes; every socket it opens (the first, and each after
a reconnect) is a CURVE one; a client whose key is not allowed, or a plain
one, gets nothing (FootfallTimeout; exit 69); bad arguments are refused
before anything is sent, naming the argument and the file.

Certificates come from the C `footfall keygen`, and are read with pyzmq's
zmq.auth.load_certificate: the same ZPL files.
"""

import json
import os
import subprocess

import pytest
import zmq
import zmq.auth

from conftest import BIN, Farm, footfall, pyfootfall
from footfall import Client, FootfallError, FootfallTimeout
from footfall.transport import load_curve_keys


@pytest.fixture(scope="module")
def keys(tmp_path_factory):
    k = tmp_path_factory.mktemp("keys")
    (k / "allow").mkdir()
    for name in ("broker", "artist", "worker", "stranger"):
        footfall(["keygen", k / name])
    for name in ("artist", "worker"):
        (k / "allow" / name).write_bytes((k / name).read_bytes())
    (k / "public-only").write_bytes((k / "artist").read_bytes())
    (k / "garbage").write_bytes(b"\x00\xffcurve\n    public-key = \"short\"\n")
    return k


class CurveFarm(Farm):
    def __init__(self, directory, keys):
        super().__init__(directory)
        self.keys = keys

    def curve(self, who):
        return ["--curve", "--cert", self.keys / who, "--server-key", self.keys / "broker"]

    def start_broker(self, *extra, store="store"):
        return super().start_broker("--curve", "--cert", self.keys / "broker", "--allow",
                                    self.keys / "allow", *extra, store=store)

    def start_worker(self, threads=2):
        self.workers.append(self._spawn("footfall-worker", [
            "--connect", self.endpoint, "--threads", threads, "--heartbeat", 250,
            "--liveness", 4, *self.curve("worker")], f"worker{len(self.workers)}"))
        return self

    def status(self):
        result = subprocess.run([str(BIN["footfall"]), "status", "--server", self.endpoint,
                                 "--json", "--timeout", "0.5", "--retries", "0",
                                 *map(str, self.curve("artist"))],
                                capture_output=True, timeout=30)
        return json.loads(result.stdout) if result.returncode == 0 else None


@pytest.fixture(scope="module")
def curve_farm(tmp_path_factory, keys):
    f = CurveFarm(tmp_path_factory.mktemp("curve-farm"), keys)
    try:
        f.start_broker()
        f.start_worker(1)
        f.wait_for_workers(1)
        yield f
    finally:
        f.stop()


def test_pyzmq_reads_the_certificates_footfall_keygen_writes(keys):
    public, secret = zmq.auth.load_certificate(str(keys / "artist_secret"))
    assert zmq.auth.load_certificate(str(keys / "artist")) == (public, None)
    assert len(public) == 40 and len(secret) == 40
    # Given the public half, the secret half beside it is read, as czmq does.
    assert load_curve_keys(keys / "artist", keys / "broker") == \
        (public, secret, zmq.auth.load_certificate(str(keys / "broker"))[0])
    assert load_curve_keys(str(keys / "artist_secret"), keys / "broker")[:2] == (public, secret)
    assert load_curve_keys(None, None) is None


def test_an_allowed_client_walks_the_in_process_bytes(curve_farm, keys, terrains, tmp_path):
    out = tmp_path / "in.mel"
    footfall(["walk", "--terrain", terrains["small"], "--rig", "biped", "--steps", 5, "-o", out])
    with Client(curve_farm.endpoint, curve_cert=keys / "artist", server_key=keys / "broker",
                timeout=10) as farm:
        assert farm.curve
        output, _ = farm.walk_output(terrains["small"], "biped", format="mel", steps=5)
        assert (output.encode() if isinstance(output, str) else output) == out.read_bytes()
        # Every socket the client opens is CURVE: the first, and the next.
        socket = farm._transport.socket()
        assert socket.getsockopt(zmq.MECHANISM) == zmq.CURVE
        farm._transport.drop()
        assert farm._transport.socket() is not socket
        assert farm._transport.socket().getsockopt(zmq.MECHANISM) == zmq.CURVE
        answers = farm.query(terrains["small"], [{"op": "snap", "p": [0.3, 1, 0.1]}])
        assert len(answers) == 1
        assert farm.status()["workers"]


def test_a_client_without_an_allowed_key_gets_nothing(curve_farm, keys):
    for kwargs in ({"curve_cert": keys / "stranger", "server_key": keys / "broker"},
                   {},  # plain
                   {"curve_cert": keys / "artist", "server_key": keys / "stranger"}):
        with Client(curve_farm.endpoint, timeout=0.5, retries=1, **kwargs) as farm:
            with pytest.raises(FootfallTimeout) as caught:
                farm.status()
            assert caught.value.code == "timeout"
            # The message says what a refusal looks like (nothing at all), as the C client's.
            assert ("with CURVE, does it allow this client" in caught.value.message) == \
                bool(kwargs), caught.value.message
            assert ("answers only CURVE clients" in caught.value.message) != bool(kwargs)
    assert "its key is not among --allow's certificates" in curve_farm.log("broker")


def test_bad_curve_arguments_are_refused_before_anything_is_sent(keys):
    def refused(code, fragment, **kwargs):
        with pytest.raises(FootfallError) as caught:
            Client("tcp://127.0.0.1:1", **kwargs)
        assert caught.value.code == code and fragment in caught.value.message, \
            (kwargs, caught.value)
    refused("bad_request", "curve_cert and server_key", curve_cert=keys / "artist")
    refused("bad_request", "curve_cert and server_key", server_key=keys / "broker")
    refused("io_error", f"curve_cert: {keys / 'nope'}: No such file",
            curve_cert=keys / "nope", server_key=keys / "broker")
    refused("io_error", "server_key", curve_cert=keys / "artist", server_key=keys)
    refused("bad_input", "no secret key", curve_cert=keys / "public-only",
            server_key=keys / "broker")
    refused("bad_input", "not a CURVE certificate", curve_cert=keys / "artist",
            server_key=keys / "garbage")
    refused("bad_request", "not a file path", curve_cert=3, server_key=keys / "broker")


def test_secret_keys_others_may_read_or_not_their_pairs_are_refused_as_the_c_programs_do(
        keys, tmp_path):
    def refused(fragment, cert):
        with pytest.raises(FootfallError) as caught:
            Client("tcp://127.0.0.1:1", curve_cert=cert, server_key=keys / "broker")
        assert caught.value.code == "bad_input" and fragment in caught.value.message, \
            caught.value
    readable = tmp_path / "readable_secret"
    readable.write_bytes((keys / "artist_secret").read_bytes())
    readable.chmod(0o644)
    refused("mode 0644): chmod 600 it", readable)
    (tmp_path / "readable").write_bytes((keys / "artist").read_bytes())
    refused("mode 0644): chmod 600 it", tmp_path / "readable")  # NAME beside NAME_secret
    # The artist's public key with the broker's secret one: a hand-edited pair.
    text = (keys / "artist_secret").read_text().splitlines()
    broker = (keys / "broker_secret").read_text().splitlines()
    secret_line = next(line for line in broker if "secret-key" in line)
    mixed = tmp_path / "mixed_secret"
    mixed.write_text("\n".join(secret_line if "secret-key" in line else line
                               for line in text) + "\n")
    mixed.chmod(0o600)
    refused("its secret key is not its public key's", mixed)
    # A broker's public certificate is never read for a secret key.
    assert load_curve_keys(keys / "artist_secret", readable)[2] is not None


def test_the_command_takes_curve_cert_and_server_key(curve_farm, keys, terrains, tmp_path):
    out = tmp_path / "in.json"
    footfall(["walk", "--terrain", terrains["small"], "--rig", "biped", "--steps", 4, "-o", out])
    walk = ["walk", "--terrain", terrains["small"], "--rig", "biped", "--steps", 4, "--server",
            curve_farm.endpoint]
    result = pyfootfall(walk + curve_farm.curve("artist"))
    assert result.returncode == 0 and result.stdout == out.read_bytes(), result.stderr
    status = ["status", "--server", curve_farm.endpoint, "--timeout", "0.5", "--retries", "0"]
    assert pyfootfall(status + ["--json"] + curve_farm.curve("artist")).returncode == 0
    # refused: nothing on stdout, exit 69, the C command's words (with CURVE and without)
    for extra in (curve_farm.curve("stranger"), []):
        result = pyfootfall(status + extra)
        c = subprocess.run([str(BIN["footfall"])] + [str(a) for a in status + extra],
                           capture_output=True, timeout=30)
        assert c.returncode == result.returncode == 69 and result.stdout == b"", result.stderr
        assert result.stderr == c.stderr, (result.stderr, c.stderr)
    for extra, fragment in ((["--curve"], "--curve: needs --cert"),
                            (["--curve", "--cert", keys / "artist"], "--server-key"),
                            (["--cert", keys / "artist"], "--cert: only with --curve"),
                            (["--curve", "--cert", keys / "nope", "--server-key",
                              keys / "broker"], f"--cert {keys / 'nope'}: No such file"),
                            (["--curve", "--cert", keys / "public-only", "--server-key",
                              keys / "broker"], "no secret key")):
        result = pyfootfall(status + extra)
        assert result.returncode == 64 and fragment in result.stderr.decode(), \
            (extra, result.stderr)
    assert b"--server-key FILE" in pyfootfall(["status", "--help"]).stdout
    # every farm command's page names the three options, batch's too (as the C command's does)
    from footfall.cli_help import PAGES
    for command in ("walk", "query", "upload", "status", "batch"):
        assert "--curve" in PAGES[command] and "--server-key FILE" in PAGES[command], command
    assert os.path.exists(keys / "artist_secret")
    # keygen is the C command's, run by this one as terrain and serve are
    result = pyfootfall(["keygen", tmp_path / "made"])
    assert result.returncode == 0, result.stderr
    public, secret = zmq.auth.load_certificate(str(tmp_path / "made_secret"))
    assert zmq.auth.load_certificate(str(tmp_path / "made")) == (public, None) and secret
    assert pyfootfall(["keygen", tmp_path / "made"]).returncode == 73   # never overwritten
