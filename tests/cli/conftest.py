"""Shared fixtures of the black-box tests of the `footfall` command (the
helpers they use are in cli_helpers.py)."""

import shutil

import pytest

import cli_helpers
from cli_helpers import run_ok

# ---------------------------------------------------------------------------
# Fixtures


class TerrainFactory:
    """Generates terrains with `footfall terrain gen` once per session and
    hands out their paths."""

    def __init__(self, directory):
        self.directory = directory
        self.cache = {}

    def __call__(self, kind, size, separation, ext="ffb", *extra):
        key = (kind, size, separation, ext) + tuple(str(e) for e in extra)
        if key not in self.cache:
            stem = "_".join(str(k) for k in (kind, size, separation) + key[4:])
            stem = "".join(c if c.isalnum() or c in "._" else "_" for c in stem)
            path = self.directory / f"{stem}.{ext}"
            run_ok(["terrain", "gen", kind, "--size", size, "--separation", separation,
                    *extra, "-o", path])
            self.cache[key] = path
        return self.cache[key]


@pytest.fixture(scope="session", autouse=True)
def footfall_binary(tmp_path_factory):
    """The binary under test, copied once for the session: other engineers
    rebuild build/ while the suite runs, and every test must see the same
    binary. The suite stops at once when it is missing."""
    source = cli_helpers.FOOTFALL
    if not source.is_file():
        pytest.exit(f"{source} does not exist: build it (make -j2 build/bin/footfall) "
                    "or set FOOTFALL_BIN", returncode=2)
    copy = tmp_path_factory.mktemp("bin") / "footfall"
    shutil.copy2(source, copy)
    cli_helpers.FOOTFALL = copy
    yield copy
    cli_helpers.FOOTFALL = source


@pytest.fixture(scope="session")
def terrain(tmp_path_factory, footfall_binary):
    """terrain(kind, size, separation, ext="ffb", *options) -> path."""
    return TerrainFactory(tmp_path_factory.mktemp("terrains"))


@pytest.fixture(scope="session")
def small_plane(terrain):
    """A 2 m plane at 0.05 m: 1600 samples, binary. Walks run off it."""
    return terrain("plane", 2, 0.05)


@pytest.fixture(scope="session")
def small_plane_ascii(terrain):
    return terrain("plane", 2, 0.05, "txt")


@pytest.fixture(scope="session")
def biped_plane(terrain):
    """A 14 m plane at 0.05 m (78,400 samples): a biped walks 8 steps from
    the centre without reaching an edge."""
    return terrain("plane", 14, 0.05)


@pytest.fixture(scope="session")
def fine_plane(terrain):
    """A 4 m plane at 0.02 m (40,000 samples), for the small rigs."""
    return terrain("plane", 4, 0.02)


@pytest.fixture(autouse=True)
def _work_in_tmp_path(tmp_path, monkeypatch):
    """Every test runs in its own directory, so a command that writes where
    it should not never litters the repository."""
    monkeypatch.chdir(tmp_path)
