"""The Docker images and the compose file, checked without a Docker engine.

No engine runs on these machines, so: the compose file is parsed and checked
for what a farm needs; each Dockerfile is read for its stages; and the build
steps both images run (docker/build.sh) are run here, on this Debian 12
machine, into a scratch prefix, and the programs they install are run.
"""

import json
import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
DOCKER = REPO / "docker"
sys.path.insert(0, str(REPO / "tests" / "lib"))
from processes import Processes  # noqa: E402


def dockerfile(role):
    text = (DOCKER / f"Dockerfile.{role}").read_text()
    # join continued lines, drop comments
    text = re.sub(r"\\\n", " ", text)
    return [line.strip() for line in text.splitlines() if line.strip() and not line.startswith("#")]


@pytest.fixture(scope="module")
def compose():
    return yaml.safe_load((DOCKER / "compose.yaml").read_text())


def test_compose_has_a_broker_with_its_store_and_a_scalable_worker_pool(compose):
    services = compose["services"]
    broker, worker = services["broker"], services["worker"]
    assert "store" in compose["volumes"]
    assert any(v.startswith("store:") and v.endswith(":/data") for v in broker["volumes"])
    assert broker["command"][:2] == ["--bind", "tcp://0.0.0.0:5555"]
    assert "--data" in broker["command"]
    assert worker["command"][:2] == ["--connect", "tcp://broker:5555"]
    assert worker["depends_on"] == ["broker"]
    assert worker["deploy"]["replicas"] >= 1
    # the broker's port is published on loopback only
    assert all(p.startswith("127.0.0.1:") for p in broker["ports"])
    for service in (broker, worker):
        assert service["stop_signal"] == "SIGTERM"
        build = service["build"]
        assert (DOCKER / build["context"] / build["dockerfile"]).resolve().is_file()


@pytest.mark.parametrize("role", ["broker", "worker"])
def test_dockerfile_builds_from_source_on_debian_12_and_runs_the_program(role):
    lines = dockerfile(role)
    froms = [l for l in lines if l.startswith("FROM ")]
    assert froms == ["FROM debian:12 AS build", "FROM debian:12"]
    assert "COPY . /src" in lines
    assert "RUN /src/docker/build.sh /src /opt/footfall /tmp/footfall-build" in lines
    assert any(l.startswith("COPY --from=build /opt/footfall/bin/") for l in lines)
    entry = [l for l in lines if l.startswith("ENTRYPOINT")]
    assert entry == [f'ENTRYPOINT ["footfall-{role}"]']
    assert "USER footfall" in lines


def test_runtime_packages_exist_in_debian():
    packages = [l.strip() for l in (DOCKER / "runtime-packages.txt").read_text().splitlines()
                if l.strip() and not l.startswith("#")]
    assert packages
    for package in packages:
        result = subprocess.run(["apt-cache", "show", package], capture_output=True, timeout=60)
        assert result.returncode == 0, f"{package} is not a Debian package here"


def test_the_images_build_steps_run_here(tmp_path):
    # The same script the Dockerfiles run, with the repository's own build
    # directory so that an already built tree is not built again.
    prefix = tmp_path / "prefix"
    result = subprocess.run([str(DOCKER / "build.sh"), str(REPO), str(prefix),
                             str(REPO / os.environ.get("FF_BUILD", "build"))],
                            capture_output=True, text=True, timeout=1200)
    assert result.returncode == 0, result.stdout + result.stderr
    for program in ("footfall", "footfall-broker", "footfall-worker"):
        path = prefix / "bin" / program
        assert path.is_file()
        run = subprocess.run([str(path), "--help"], capture_output=True, text=True, timeout=30)
        assert run.returncode == 0 and "usage" in run.stdout.lower(), program


def test_the_curve_override_runs_the_farm_with_the_keys_its_comment_makes(tmp_path):
    """compose.curve.yaml over compose.yaml: its commands, run here as they
    are (the container paths mapped to a scratch directory, the broker's
    address to loopback), after the steps its comment gives."""
    curve = yaml.safe_load((DOCKER / "compose.curve.yaml").read_text())["services"]
    broker, worker = curve["broker"]["command"], curve["worker"]["command"]
    assert "./keys:/keys:ro" in curve["broker"]["volumes"]
    assert "./keys:/keys:ro" in curve["worker"]["volumes"]
    assert any(v.endswith(":/data") for v in curve["broker"]["volumes"])  # the store kept
    build = REPO / os.environ.get("FF_BUILD", "build") / "bin"
    keys = tmp_path / "keys"
    steps = [line.split("#")[1].strip() for line in
             (DOCKER / "compose.curve.yaml").read_text().splitlines()
             if line.startswith("#   ") and ("keygen" in line or "mkdir" in line
                                              or line.startswith("#   cp"))]
    assert len(steps) == 4, steps
    for step in steps:  # mkdir, keygen broker, keygen worker, cp
        words = [w.replace("docker/keys", str(keys)) for w in step.split()]
        if words[0] == "footfall":
            words[0] = str(build / "footfall")
        subprocess.run(words, check=True, capture_output=True, timeout=30)
    with socket.socket() as s:  # a free loopback port
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]

    def mapped(command):
        out = [str(a).replace("/keys", str(keys)).replace("/data", str(tmp_path / "store"))
               for a in command]
        return [a.replace("tcp://0.0.0.0:5555", f"tcp://127.0.0.1:{port}")
                 .replace("tcp://broker:5555", f"tcp://127.0.0.1:{port}") for a in out]
    processes = Processes(tmp_path)
    log = processes.log_path("broker")
    try:
        processes.spawn([build / "footfall-broker", *mapped(broker)], "broker")
        processes.spawn([build / "footfall-worker", *mapped(worker), "--threads", "1"], "worker")
        # an artist's key, allowed the way the comment says (the broker re-reads the directory)
        subprocess.run([str(build / "footfall"), "keygen", str(keys / "anna")], check=True,
                       capture_output=True, timeout=30)
        (keys / "allowed" / "anna").write_bytes((keys / "anna").read_bytes())
        status = [str(build / "footfall"), "status", "--server", f"tcp://127.0.0.1:{port}",
                  "--json", "--timeout", "1", "--retries", "0", "--curve", "--cert",
                  str(keys / "anna_secret"), "--server-key", str(keys / "broker")]
        deadline = time.monotonic() + 30
        while True:
            result = subprocess.run(status, capture_output=True, timeout=30)
            if result.returncode == 0 and json.loads(result.stdout)["workers"]:
                break
            assert time.monotonic() < deadline, "no CURVE worker registered with the override"
            time.sleep(0.2)
    finally:
        processes.stop()   # SIGTERM: each must exit 0, with no sanitizer report
    assert "CURVE: refused" not in log.read_text()
