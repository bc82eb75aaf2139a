"""CURVE on the farm (issue 5, docs/security.md), with real processes:
`footfall keygen` writes a certificate pair czmq and pyzmq both read; a
broker run with --curve --cert --allow answers only the clients and workers
whose public certificates are in its --allow directory, and logs the ones
it refuses; an allowed client and worker walk, and the output is the
in-process output byte for byte; and the traffic is encrypted: a plain TCP
relay the test puts between the clients and the broker records every byte,
and what is plain text in a run without CURVE (the MDP header, the rig's
foot names, the terrain id) is nowhere in the CURVE run's bytes.
Usage errors name the option and the file. Binding beyond loopback without
--curve warns.

Every process on loopback, on free ports; every wait with a deadline.
"""

import json
import os
import selectors
import socket
import stat
import subprocess
import threading
import time

import pytest
import zmq.auth

from conftest import BROKER, FOOTFALL, WORKER, Farm, Processes, free_port, run, until

FEET = ("Zebra_left_hoof", "Zebra_right_hoof")  # plain text a capture can look for


def keygen(path, *extra, check=True):
    return run(["keygen", path, *extra], check=check)


@pytest.fixture
def keys(tmp_path):
    """Certificates: the broker's, an allowed client's and worker's (their
    public halves in allow/), and a stranger's that is not allowed."""
    k = tmp_path / "keys"
    allow = k / "allow"
    allow.mkdir(parents=True)
    for name in ("broker", "client", "worker", "stranger"):
        keygen(k / name)
    for name in ("client", "worker"):
        (allow / name).write_bytes((k / name).read_bytes())
    return k


@pytest.fixture
def rig(tmp_path):
    text = json.loads(run(["rig", "template", "biped"]).stdout)
    for foot, name in zip(text["feet"], FEET):
        foot["name"] = name
    path = tmp_path / "zebra.json"
    path.write_text(json.dumps(text))
    return path


def curve_args(keys, who):
    return ["--curve", "--cert", keys / who, "--server-key", keys / "broker"]


class CurveFarm(Farm):
    """A farm whose broker runs with --curve; status asks as the allowed
    client."""

    def __init__(self, directory, keys):
        super().__init__(directory)
        self.keys = keys

    def start_broker(self, *extra):
        return super().start_broker("--curve", "--cert", self.keys / "broker_secret",
                                    "--allow", self.keys / "allow", *extra)

    def start_worker(self, threads=1, who="worker"):
        return super().start_worker(threads, *curve_args(self.keys, who))

    def status(self, timeout=2.0):
        result = subprocess.run([str(FOOTFALL), "status", "--server", self.endpoint, "--json",
                                 "--timeout", str(timeout), "--retries", "0",
                                 *map(str, curve_args(self.keys, "client"))],
                                capture_output=True, timeout=30)
        return json.loads(result.stdout) if result.returncode == 0 else None


@pytest.fixture
def curve_farm(tmp_path, keys):
    if not (BROKER.is_file() and WORKER.is_file()):
        pytest.fail(f"{BROKER} and {WORKER} must be built (make)")
    f = CurveFarm(tmp_path, keys)
    yield f
    f.stop()


class Relay:
    """A plain TCP relay on a free loopback port to `target` (host, port):
    every connection it accepts gets its own connection to the target, and
    every byte forwarded either way is kept in `captured`. One thread, one
    selector; stop() closes everything."""

    def __init__(self, target):
        self.target = target
        self.listener = socket.socket()
        self.listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.listener.bind(("127.0.0.1", 0))
        self.listener.listen(16)
        self.port = self.listener.getsockname()[1]
        self.endpoint = f"tcp://127.0.0.1:{self.port}"
        self.captured = bytearray()
        self.lock = threading.Lock()
        self.stopping = threading.Event()
        self.selector = selectors.DefaultSelector()
        self.selector.register(self.listener, selectors.EVENT_READ, None)
        self.sockets = [self.listener]
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def bytes(self):
        with self.lock:
            return bytes(self.captured)

    def _close_pair(self, a, b):
        for s in (a, b):
            try:
                self.selector.unregister(s)
            except (KeyError, ValueError):
                pass
            s.close()

    def _run(self):
        while not self.stopping.is_set():
            for key, _ in self.selector.select(timeout=0.1):
                if key.data is None:
                    inside, _ = self.listener.accept()
                    try:
                        outside = socket.create_connection(self.target, timeout=5)
                    except OSError:
                        inside.close()  # the broker is not there: the peer sees a reset
                        continue
                    self.sockets += [inside, outside]
                    self.selector.register(inside, selectors.EVENT_READ, outside)
                    self.selector.register(outside, selectors.EVENT_READ, inside)
                    continue
                source, sink = key.fileobj, key.data
                try:
                    data = source.recv(65536)
                except OSError:
                    data = b""
                if not data:
                    self._close_pair(source, sink)
                    continue
                with self.lock:
                    self.captured += data
                try:
                    sink.sendall(data)
                except OSError:
                    self._close_pair(source, sink)

    def stop(self):
        self.stopping.set()
        self.thread.join(timeout=10)
        for s in self.sockets:
            s.close()
        self.selector.close()


def in_process_walk(terrains, rig, tmp_path, steps=6):
    out = tmp_path / "in-process.json"
    run(["walk", "--terrain", terrains["small"], "--rig", rig, "--steps", steps, "-o", out])
    return out.read_bytes()


def farm_walk(endpoint, terrains, rig, tmp_path, extra=(), steps=6, timeout=10, check=True):
    out = tmp_path / f"farm-{time.monotonic_ns()}.json"
    result = run(["walk", "--terrain", terrains["small"], "--rig", rig, "--steps", steps,
                  "--server", endpoint, "--timeout", timeout, "--retries", 0, "-o", out,
                  *extra], check=check)
    return result, (out.read_bytes() if out.exists() else None)


def terrain_id(terrains):
    return json.loads(run(["terrain", "info", terrains["small"]]).stdout)["id"]


def plain_text_of(terrains):
    return [b"MDPC02", b"MDPW02", terrain_id(terrains).encode(), *(f.encode() for f in FEET)]


# -- keygen -------------------------------------------------------------------

def test_keygen_writes_a_pair_czmq_and_pyzmq_read_and_never_overwrites(tmp_path):
    name = tmp_path / "artist"
    result = keygen(name)
    secret = tmp_path / "artist_secret"
    assert stat.S_IMODE(os.stat(secret).st_mode) == 0o600
    public_key, no_secret = zmq.auth.load_certificate(str(name))
    same_public, secret_key = zmq.auth.load_certificate(str(secret))
    assert no_secret is None and same_public == public_key and len(secret_key) == 40
    assert public_key.decode() in result.stdout.decode()
    assert b"secret-key" not in name.read_bytes()
    # Again: refused, naming the file; nothing changed.
    before = (name.read_bytes(), secret.read_bytes())
    again = keygen(name, check=False)
    assert again.returncode == 73 and str(name) in again.stderr.decode()
    assert "--force" in again.stderr.decode()
    assert (name.read_bytes(), secret.read_bytes()) == before
    # Only the secret half there: refused too.
    name.unlink()
    again = keygen(name, check=False)
    assert again.returncode == 73 and str(secret) in again.stderr.decode()
    # --force: a new pair.
    keygen(name, "--force")
    assert zmq.auth.load_certificate(str(name))[0] != public_key
    assert stat.S_IMODE(os.stat(secret).st_mode) == 0o600
    # A directory that is not there: the path and the errno's text.
    bad = keygen(tmp_path / "no" / "such" / "dir" / "k", check=False)
    assert bad.returncode == 73 and "No such file or directory" in bad.stderr.decode()
    assert str(tmp_path / "no" / "such" / "dir" / "k") in bad.stderr.decode()
    assert not list((tmp_path).glob("**/*.tmp*"))
    for args in ([], ["a", "b"], ["--bogus", "x"]):
        assert run(["keygen", *args], check=False).returncode == 64
    assert run(["keygen", "--help"]).stdout.startswith(b"footfall keygen")


# -- usage errors ---------------------------------------------------------------

def test_curve_usage_errors_name_the_option_and_the_file(tmp_path, keys):
    data = tmp_path / "store"
    cases = [
        ([BROKER, "--data", data, "--curve"], "--curve: needs --cert"),
        ([BROKER, "--data", data, "--curve", "--cert", keys / "broker"], "--allow"),
        ([BROKER, "--data", data, "--curve", "--cert", keys / "nope", "--allow", keys / "allow"],
         f"--cert {keys / 'nope'}: No such file or directory"),
        ([BROKER, "--data", data, "--curve", "--cert", keys / "allow" / "client",
          "--allow", keys / "allow"], "no secret key"),
        ([BROKER, "--data", data, "--curve", "--cert", keys / "broker",
          "--allow", keys / "missing"], f"--allow {keys / 'missing'}: No such file"),
        ([BROKER, "--data", data, "--cert", keys / "broker"], "--cert: only with --curve"),
        ([BROKER, "--data", data, "--max-steps", "0"], "--max-steps"),
        ([BROKER, "--data", data, "--max-queries", "x"], "--max-queries"),
        ([WORKER, "--curve"], "--curve: needs --cert"),
        ([WORKER, "--curve", "--cert", keys / "worker"], "--server-key"),
        ([WORKER, "--curve", "--cert", keys / "nope", "--server-key", keys / "broker"],
         f"--cert {keys / 'nope'}: No such file or directory"),
        ([WORKER, "--curve", "--cert", keys / "allow" / "worker", "--server-key",
          keys / "broker"], "no secret key"),
        ([WORKER, "--curve", "--cert", keys / "worker", "--server-key", keys / "gone"],
         f"--server-key {keys / 'gone'}: No such file"),
        ([WORKER, "--server-key", keys / "broker"], "--server-key: only with --curve"),
        ([WORKER, "--max-steps", "0"], "--max-steps"),
        ([FOOTFALL, "status", "--server", "tcp://127.0.0.1:1", "--curve"], "--curve: needs"),
        ([FOOTFALL, "upload", keys / "broker", "--server", "tcp://127.0.0.1:1", "--cert",
          keys / "client"], "--cert: only with --curve"),
        ([FOOTFALL, "walk", "--terrain", "t", "--rig", "biped", "--server", "tcp://127.0.0.1:1",
          "--curve", "--cert", keys / "nope", "--server-key", keys / "broker"],
         f"--cert {keys / 'nope'}: No such file"),
        ([FOOTFALL, "batch", keys / "broker", "-o", tmp_path / "out", "--server",
          "tcp://127.0.0.1:1", "--curve", "--cert", keys / "allow" / "client", "--server-key",
          keys / "broker"], "no secret key"),
        ([FOOTFALL, "query", "--terrain", keys / "broker", "--server", "tcp://127.0.0.1:1",
          "--curve", "--cert", keys / "client", "--server-key", keys / "garbage"],
         "--server-key"),
        ([BROKER, "--data", data, "--c", "x"], "--c: an unknown option, or the start of more"),
        ([BROKER, "--data", data, "--allow"], "--allow: needs a value"),
        # an abbreviation of two options names both
        ([FOOTFALL, "status", "--serv", "tcp://127.0.0.1:1"],
         "ambiguous option '--serv': --server, --server-key?"),
        ([FOOTFALL, "walk", "--terrain", "t", "--rig", "biped", "--serv=tcp://127.0.0.1:1"],
         "ambiguous option '--serv': --server, --server-key?"),
        # a secret other users may read, and a pair whose halves differ
        ([FOOTFALL, "status", "--server", "tcp://127.0.0.1:1", "--curve", "--cert",
          keys / "open_secret", "--server-key", keys / "broker"], "chmod 600"),
        ([WORKER, "--curve", "--cert", keys / "mixed_secret", "--server-key", keys / "broker"],
         "not its public key's"),
    ]
    (keys / "garbage").write_bytes(b"not a certificate\n")
    (keys / "open_secret").write_bytes((keys / "client_secret").read_bytes())
    (keys / "open_secret").chmod(0o644)
    mixed = (keys / "client_secret").read_text().splitlines(keepends=True)
    stranger = (keys / "stranger_secret").read_text()
    mixed = [line for line in mixed if "secret-key" not in line] + \
        [line for line in stranger.splitlines(keepends=True) if "secret-key" in line]
    (keys / "mixed_secret").write_text("".join(mixed))
    (keys / "mixed_secret").chmod(0o600)
    for args, fragment in cases:
        result = subprocess.run([str(a) for a in args], capture_output=True, timeout=30)
        err = result.stderr.decode()
        assert result.returncode == 64 and fragment in err, (args, result.returncode, err)


# -- the farm -------------------------------------------------------------------

def test_allowed_client_and_worker_walk_the_in_process_bytes_encrypted(
        curve_farm, keys, terrains, rig, tmp_path):
    curve_farm.start_broker()
    curve_farm.start_worker(2)
    curve_farm.wait_for_workers(2)
    relay = Relay(("127.0.0.1", curve_farm.port))
    try:
        result, output = farm_walk(relay.endpoint, terrains, rig, tmp_path,
                                   curve_args(keys, "client"))
        assert output == in_process_walk(terrains, rig, tmp_path)
        captured = relay.bytes()
    finally:
        relay.stop()
    assert len(captured) > 10000  # the terrain went through the relay
    for text in plain_text_of(terrains):
        if text != b"MDPW02":  # the workers connect directly
            assert text not in captured, text
    assert b"CURVE" in captured  # the ZMTP greeting names the mechanism
    # Every socket the worker opens is CURVE: its terrain fetch went through.
    status = curve_farm.status()
    assert status["jobs"]["done"] >= 1 and status["workers"]
    # Allowed peers are never logged as refused: not even the worker's
    # endpoint probe, which connects and closes at its start.
    assert "CURVE: refused" not in curve_farm.log("broker")


def test_a_plain_farm_through_the_relay_shows_the_plain_text(farm, terrains, rig, tmp_path):
    """The control: the same capture without CURVE holds every marker."""
    farm.start_broker()
    relay = Relay(("127.0.0.1", farm.port))
    try:
        farm.start_worker(1)
        # the worker too, through the relay, so its MDPW02 shows
        worker = farm._spawn(WORKER, ["--connect", relay.endpoint, "--threads", 1,
                                      "--heartbeat", 250, "--liveness", 4], "relayed-worker")
        farm.workers.append(worker)
        farm.wait_for_workers(2)
        _, output = farm_walk(relay.endpoint, terrains, rig, tmp_path)
        assert output == in_process_walk(terrains, rig, tmp_path)
        captured = relay.bytes()
    finally:
        relay.stop()
    for text in plain_text_of(terrains):
        assert text in captured, text


def test_the_worker_is_encrypted_too(curve_farm, keys, terrains, rig, tmp_path):
    """A CURVE worker through the relay: no MDPW02, no foot names (the job's
    rig and the walk's output), no terrain id in its traffic."""
    curve_farm.start_broker()
    relay = Relay(("127.0.0.1", curve_farm.port))
    try:
        worker = curve_farm._spawn(WORKER, ["--connect", relay.endpoint, "--threads", 1,
                                            "--heartbeat", 250, "--liveness", 4,
                                            *curve_args(keys, "worker")], "relayed-worker")
        curve_farm.workers.append(worker)
        curve_farm.wait_for_workers(1)
        _, output = farm_walk(curve_farm.endpoint, terrains, rig, tmp_path,
                              curve_args(keys, "client"))
        assert output == in_process_walk(terrains, rig, tmp_path)
        captured = relay.bytes()
    finally:
        relay.stop()
    assert len(captured) > 10000  # the worker fetched the terrain through it
    for text in plain_text_of(terrains):
        assert text not in captured, text


def test_a_client_without_an_allowed_key_gets_nothing(curve_farm, keys, terrains, rig, tmp_path):
    curve_farm.start_broker()
    curve_farm.start_worker(1)
    curve_farm.wait_for_workers(1)
    started = time.monotonic()
    for extra in (curve_args(keys, "stranger"),  # a key not in --allow
                  [],  # no CURVE at all
                  ["--curve", "--cert", keys / "client", "--server-key", keys / "stranger"]):
        result, output = farm_walk(curve_farm.endpoint, terrains, rig, tmp_path, extra,
                                   timeout=1, check=False)
        assert result.returncode == 69 and output is None, (extra, result.stderr)
        # silence until the deadline, or at once when the refused handshake
        # left nothing to queue the request on
        assert b"no reply" in result.stderr or b"CURVE handshake" in result.stderr \
            or not extra, result.stderr
        if not extra:  # a plain client is told what a CURVE broker does to it
            assert b"only CURVE clients" in result.stderr, result.stderr
        status = subprocess.run([str(FOOTFALL), "status", "--server", curve_farm.endpoint,
                                 "--timeout", "1", "--retries", "0", *map(str, extra)],
                                capture_output=True, timeout=30)
        assert status.returncode == 69 and status.stdout == b""
    assert time.monotonic() - started < 30
    until(lambda: "its key is not among --allow's certificates" in curve_farm.log("broker"),
          10, "the broker to log the stranger's refusal")
    until(lambda: "CURVE handshake did not finish" in curve_farm.log("broker")
          or "not a CURVE client" in curve_farm.log("broker"),
          10, "the broker to log the plain client's refusal")
    s = curve_farm.status()
    assert s["jobs"]["done"] == 0 and s["broker"]["store_terrains"] == 0  # nothing got in


def test_a_worker_without_an_allowed_key_cannot_register(curve_farm, keys, terrains, rig,
                                                         tmp_path):
    curve_farm.start_broker()
    curve_farm.start_worker(2, who="stranger")
    until(lambda: curve_farm.log("broker").count("its key is not among") >= 2, 15,
          "the broker to refuse the stranger's connections")
    # Its attempts go on (ZeroMQ reconnects); none of them registers.
    result, output = farm_walk(curve_farm.endpoint, terrains, rig, tmp_path,
                               curve_args(keys, "client"), timeout=1.5, check=False)
    assert result.returncode == 69 and output is None
    status = curve_farm.status()
    assert status["workers"] == [] and status["jobs"]["done"] == 0
    assert "terrain" not in curve_farm.log("worker0")  # no job, no fetch reached it
    # An allowed worker then takes the queued job's retry.
    curve_farm.start_worker(1)
    curve_farm.wait_for_workers(1)
    _, output = farm_walk(curve_farm.endpoint, terrains, rig, tmp_path,
                          curve_args(keys, "client"))
    assert output == in_process_walk(terrains, rig, tmp_path)
    assert [w["connections"] for w in curve_farm.status()["workers"]] == [1]


def test_the_allowed_directory_is_read_again_when_it_changes(curve_farm, keys, terrains, rig,
                                                            tmp_path):
    curve_farm.start_broker()
    args = curve_args(keys, "stranger")
    status = [str(FOOTFALL), "status", "--server", curve_farm.endpoint, "--timeout", "1",
              "--retries", "0", *map(str, args)]
    assert subprocess.run(status, capture_output=True, timeout=30).returncode == 69
    (keys / "allow" / "stranger").write_bytes((keys / "stranger").read_bytes())
    until(lambda: subprocess.run(status, capture_output=True, timeout=30).returncode == 0, 20,
          "the stranger, now allowed, to be answered")


def test_an_allowed_directory_named_star_allows_only_its_certificates(curve_farm, keys,
                                                                     monkeypatch):
    # czmq's zauth reads the location "*" as "allow every key": a directory
    # of that name must still allow only the certificates in it.
    star = keys / "*"
    star.mkdir()
    (star / "client").write_bytes((keys / "client").read_bytes())
    import conftest
    monkeypatch.setattr(conftest, "BROKER", BROKER.resolve())  # found from another directory
    monkeypatch.setitem(globals(), "FOOTFALL", FOOTFALL.resolve())
    monkeypatch.chdir(keys)
    curve_farm.start_broker("--allow", "*")  # the last --allow is the one used
    assert curve_farm.status() is not None  # the allowed client is answered
    stranger = subprocess.run([str(FOOTFALL), "status", "--server", curve_farm.endpoint,
                               "--timeout", "1", "--retries", "0",
                               *map(str, curve_args(keys, "stranger"))],
                              capture_output=True, timeout=30)
    assert stranger.returncode == 69 and stranger.stdout == b"", stranger.stdout
    until(lambda: "its key is not among --allow's certificates" in curve_farm.log("broker"),
          10, "the broker to log the stranger's refusal")


def test_files_in_the_allowed_directory_that_are_no_certificates_let_no_one_in(curve_farm,
                                                                               keys):
    mixed = keys / "mixed"
    (mixed / "sub").mkdir(parents=True)
    (mixed / "client").write_bytes((keys / "client").read_bytes())
    (mixed / "garbage").write_bytes(b"\x00\x01\xff not ZPL\n  = = \"\n")
    (mixed / "short").write_text('curve\n    public-key = "short"\n')
    (mixed / "sub" / "empty").write_bytes(b"")
    curve_farm.start_broker("--allow", mixed)
    assert curve_farm.status() is not None  # the certificate among them still counts
    stranger = subprocess.run([str(FOOTFALL), "status", "--server", curve_farm.endpoint,
                               "--timeout", "1", "--retries", "0",
                               *map(str, curve_args(keys, "stranger"))],
                              capture_output=True, timeout=30)
    assert stranger.returncode == 69
    assert curve_farm.broker.poll() is None


def test_a_flood_of_refusals_is_logged_at_a_bounded_rate_and_counted(curve_farm, keys):
    curve_farm.start_broker()
    public, secret = zmq.auth.load_certificate(str(keys / "stranger_secret"))
    server, _ = zmq.auth.load_certificate(str(keys / "broker"))
    context = zmq.Context()
    sockets = []
    try:
        for _ in range(150):  # far more than 20 a second (BROKER_NOTES_PER_SECOND)
            s = context.socket(zmq.DEALER)
            s.setsockopt(zmq.LINGER, 0)
            s.curve_publickey, s.curve_secretkey, s.curve_serverkey = public, secret, server
            s.connect(curve_farm.endpoint)
            sockets.append(s)
        # The count of those held back is logged after their second, though
        # no refusal follows to carry it. The 150 handshakes are not all
        # done in the first second: wait until every one is told.
        def told():
            log = curve_farm.log("broker")
            lines = log.count("its key is not among --allow's certificates")
            held = sum(int(line.split("CURVE: ")[1].split()[0]) for line in log.splitlines()
                       if "more refusals not logged" in line)
            return (lines, held) if lines + held >= 150 else None
        lines, held = until(told, 15, "the broker to log or count 150 refusals")
    finally:
        for s in sockets:
            s.close()
        context.term()
    assert held > 0 and lines < 150, (lines, held)
    assert curve_farm.status() is not None  # the broker still answers


# -- binding beyond loopback ----------------------------------------------------

def test_binding_beyond_loopback_without_curve_warns(tmp_path, keys):
    def broker_log(bind, *extra):
        processes = Processes(tmp_path)
        process = processes.spawn([BROKER, "--bind", bind, "--data", tmp_path / "store", *extra],
                                  f"broker-{time.monotonic_ns()}")
        try:
            until(lambda: "footfall-broker 0" in process.log() or process.poll() is not None,
                  20, "the broker to start")
            assert process.poll() is None, process.log()
        finally:
            processes.stop()   # SIGTERM: exit 0 and no sanitizer report, or this fails
        return process.log()

    text = broker_log(f"tcp://0.0.0.0:{free_port()}")
    assert "warning: --bind tcp://0.0.0.0:" in text and "use --curve" in text
    text = broker_log(f"tcp://0.0.0.0:{free_port()}", "--curve", "--cert", keys / "broker",
                      "--allow", keys / "allow")
    assert "warning" not in text
    # Judged on the address bound: the loopback interface by name is loopback.
    for bind in (f"tcp://127.0.0.1:{free_port()}", f"ipc://{tmp_path}/broker.ipc",
                 f"tcp://lo:{free_port()}"):
        assert "warning" not in broker_log(bind), bind
