"""Output to something other than a regular file: a FIFO (as a pipeline
would give), a directory. Regular files are written beside the target and
renamed over it (no half-written output under the real name); anything else
must be written to as it is, because a rename would replace the node itself
(as root, `-o /dev/null` once left a regular file in /dev)."""
import os
import stat
import threading

from cli_helpers import run, run_ok


def _read_fifo(path, into):
    with open(path, "rb") as fifo:
        into.append(fifo.read())


def _write_through_fifo(tmp_path, args):
    fifo = tmp_path / "out"  # no extension: .fifo would name no format
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=_read_fifo, args=(fifo, got), daemon=True)
    reader.start()
    code, _, stderr = run(args + ["-o", str(fifo)])
    reader.join(timeout=30)
    assert not reader.is_alive(), "nothing closed the FIFO"
    assert stat.S_ISFIFO(os.stat(fifo).st_mode), "the FIFO was replaced"
    assert [p.name for p in tmp_path.iterdir() if ".tmp." in p.name] == []
    return code, stderr, got[0]


def test_walk_writes_into_a_fifo_and_leaves_it_a_fifo(tmp_path, small_plane):
    args = ["walk", "--terrain", str(small_plane), "--rig", "biped", "--steps", "2"]
    code, stderr, data = _write_through_fifo(tmp_path, args)
    assert code == 0, stderr
    assert data == run_ok(args).encode()


def test_terrain_gen_writes_into_a_fifo_and_leaves_it_a_fifo(tmp_path):
    args = ["terrain", "gen", "plane", "--size", "1", "--separation", "0.1"]
    code, stderr, data = _write_through_fifo(tmp_path, args + ["--format", "ascii"])
    assert code == 0, stderr
    assert data.startswith(b"# footfall terrain: 100 samples")


def test_output_to_a_directory_is_refused_and_leaves_it(tmp_path, small_plane):
    code, _, stderr = run(["walk", "--terrain", str(small_plane), "--rig", "biped",
                           "-o", str(tmp_path)])
    assert code == 73
    assert f"{tmp_path}: is a directory" in stderr
    assert tmp_path.is_dir() and list(tmp_path.iterdir()) == []
