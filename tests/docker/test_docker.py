"""The Docker images and the compose file, checked without a Docker engine.

No engine runs on these machines, so: the compose file is parsed and checked
for what a farm needs; each Dockerfile is read for its stages; and the build
steps both images run (docker/build.sh) are run here, on this Debian 12
machine, into a scratch prefix, and the programs they install are run.
"""

import os
import re
import subprocess
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
DOCKER = REPO / "docker"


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
