"""Workers say who they are, and the broker says when one is lost (issue 15,
§2): READY's report carries host, pid and --name; `footfall status`, the
status JSON and /metrics show them; a killed or silenced worker is logged
with them and the count of its jobs requeued; an older worker's report,
without them, still registers; a bad one is refused."""

import re
import signal
import socket
import subprocess
import urllib.request

import msgpack
import zmq

from conftest import FOOTFALL, WORKER, run, until


def host_id():
    return re.sub(r"[^A-Za-z0-9_.-]", "_", socket.gethostname())[:64]


def dashboard_url(farm):
    found = until(lambda: re.search(r"dashboard on (http://127\.0\.0\.1:\d+/)",
                                    farm.log("broker")), 20, "the dashboard's address")
    return found.group(1)


def the_worker(farm, name):
    def found():
        s = farm.status()
        return s and next((w for w in s["workers"] if w.get("name") == name), None)
    return until(found, 20, f"worker {name} in the status")


def test_status_metrics_and_table_show_who_a_worker_is(farm):
    farm.start_broker("--http", "127.0.0.1:0")
    process = farm.start_worker(2, "--name", "render-07")
    w = the_worker(farm, "render-07")
    assert w["host"] == host_id() and w["pid"] == process.pid, w
    assert w["connections"] == 2 and re.fullmatch(r"[0-9a-f]{32}", w["worker"]), w

    table = run(["status", "--server", farm.endpoint]).stdout.decode()
    header, row = [line for line in table.splitlines() if "render-07" in line or
                   line.startswith("worker ")]
    assert header.split()[:4] == ["worker", "name", "host", "pid"], header
    assert row.split()[:4] == [w["worker"], "render-07", host_id()[:20], str(process.pid)], row

    url = dashboard_url(farm) + "metrics"
    labels = (f'worker="{w["worker"]}",name="render-07",host="{host_id()}",'
              f'pid="{process.pid}"')

    def metrics():  # the dashboard's snapshot is up to 250 ms old: until it has the worker
        with urllib.request.urlopen(url, timeout=5) as response:
            text = response.read().decode()
        return f"footfall_worker_connections{{{labels}}} 2\n" in text
    until(metrics, 10, "the worker's samples, labelled with who it is, in /metrics")


def test_a_worker_without_a_name_still_has_its_host_and_pid(farm):
    farm.start_broker()
    process = farm.start_worker(1)
    farm.wait_for_workers(1)
    [w] = farm.status()["workers"]
    assert "name" not in w and w["host"] == host_id() and w["pid"] == process.pid, w
    table = run(["status", "--server", farm.endpoint]).stdout.decode()
    assert re.search(rf"^{w['worker']}\s+-\s+\S+\s+{process.pid}\s", table, re.M), table


def test_a_bad_name_is_a_usage_error():
    for bad in ("has space", "x" * 65, ""):
        result = subprocess.run([str(WORKER), "--connect", "tcp://127.0.0.1:1", "--name", bad],
                                capture_output=True, timeout=30)
        assert result.returncode == 64, (bad, result.stderr)
        assert b"--name" in result.stderr


def test_a_killed_worker_is_logged_with_who_it_was_and_its_jobs(farm, tmp_path):
    farm.start_broker()
    victim = farm.start_worker(2, "--name", "victim")
    w = the_worker(farm, "victim")
    big = tmp_path / "big.ffb"
    run(["terrain", "gen", "hills", "--size", 60, "--separation", 0.05, "-o", big])
    run(["upload", big, "--server", farm.endpoint])
    client = subprocess.Popen([str(FOOTFALL), "walk", "--terrain", str(big), "--rig", "biped",
                               "--steps", "6", "--server", farm.endpoint, "--timeout", "60"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        until(lambda: (farm.status() or {}).get("jobs", {}).get("running", 0) >= 1, 20,
              "the job to start on the victim")
        victim.send_signal(signal.SIGKILL)
        line = until(lambda: re.search(r"worker (\S+) \(name (\S+), host (\S+), pid (\d+)\) "
                                       r"lost: ([^:]+): (\d+) connections?, (\d+) jobs? requeued",
                                       farm.log("broker")), 10, "the loss in the broker's log")
        assert line.groups()[:4] == (w["worker"], "victim", host_id(), str(victim.pid))
        assert "connection closed" in line.group(5)
        assert (line.group(6), line.group(7)) == ("2", "1"), line.group(0)
        farm.start_worker(1)
        client.wait(timeout=120)
        assert client.returncode == 0, client.stderr.read()
    finally:
        if client.poll() is None:
            client.kill()
            client.wait()
        client.stderr.close()


def test_a_silent_worker_is_logged_when_it_expires(farm):
    farm.start_broker()  # heartbeat 250 ms x liveness 4: silent 1 s and it expires
    stalled = farm.start_worker(1, "--name", "stalled")
    w = the_worker(farm, "stalled")
    stalled.send_signal(signal.SIGSTOP)
    try:
        line = until(lambda: re.search(r"worker (\S+) \(name stalled, host \S+, pid (\d+)\) lost: "
                                       r"silent too long \(expired\): 1 connection, 0 jobs "
                                       r"requeued", farm.log("broker")), 10, "the expiry")
        assert line.group(1) == w["worker"] and line.group(2) == str(stalled.pid)
    finally:
        stalled.send_signal(signal.SIGCONT)
    # back, it registers again (a new READY)
    the_worker(farm, "stalled")


def raw_ready(endpoint, report):
    s = zmq.Context.instance().socket(zmq.DEALER)
    s.linger = 0
    s.connect(endpoint)
    s.send_multipart([b"MDPW02", b"\x01", b"footfall.worker", msgpack.packb(report)])
    return s


def base_report(worker):
    return {"v": 1, "worker": worker, "threads": 1, "cache_bytes": 0, "cache_limit": 100,
            "cached": []}


def test_an_older_workers_report_registers_and_a_bad_identity_is_refused(farm):
    farm.start_broker()
    old = raw_ready(farm.endpoint, base_report("oldworker"))
    bad = raw_ready(farm.endpoint, dict(base_report("badworker"), name="no spaces"))
    try:
        def beat():  # alive: the broker's liveness is 1 s
            old.send_multipart([b"MDPW02", b"\x05"])
            return True

        s = until(lambda: beat() and (lambda st: st if st and any(
            w["worker"] == "oldworker" for w in st["workers"]) else None)(farm.status()), 10,
            "the older worker registered")
        [older] = [w for w in s["workers"] if w["worker"] == "oldworker"]
        assert not {"name", "host", "pid"} & set(older), older
        beat()
        table = run(["status", "--server", farm.endpoint]).stdout.decode()
        assert re.search(r"^oldworker\s+-\s+-\s+-\s", table, re.M), table
        # the bad one got DISCONNECT and is not listed
        assert bad.poll(5000), "no DISCONNECT"
        assert bad.recv_multipart()[:2] == [b"MDPW02", b"\x06"]
        assert all(w["worker"] != "badworker" for w in farm.status()["workers"])
        until(lambda: "name: \"no spaces\"" in farm.log("broker"), 5, "the refusal logged")
    finally:
        old.close()
        bad.close()
    # the older worker is lost (its socket closed, or silent): logged, named by what it has
    until(lambda: re.search(r"worker oldworker \(name -, host \?, pid \?\) lost: ",
                            farm.log("broker")), 10, "the older worker's loss")

