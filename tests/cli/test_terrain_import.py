"""footfall terrain import: tiny OBJ and STL meshes written here, sampled at
a separation S. The sample count is about c x area / S^2 with c = 0.70 (the
saturation density of random sequential disk packing that docs/mesh-import.md
and FF_MESH_DENSITY state), within 10%; normals are unit, up for an open
plane and outward for a closed cube; no two samples are closer than S and no
point of the surface is farther than 1.151 S from a sample."""

import math
import struct

import pytest

from cli_helpers import (
    EXIT_DATA,
    EXIT_NOINPUT,
    EXIT_OK,
    EXIT_USAGE,
    read_ascii_terrain,
    read_binary_terrain,
    run,
    terrain_info,
)

DENSITY = 0.70
COVERAGE = 1.151

PLANE_VERTICES = [(-1, 0, -1), (1, 0, -1), (1, 0, 1), (-1, 0, 1)]
PLANE_FACES = [(0, 2, 1), (0, 3, 2)]  # wound to face up

CUBE_VERTICES = [(x, y, z) for z in (-0.5, 0.5) for y in (-0.5, 0.5) for x in (-0.5, 0.5)]
# Deliberately wound inward: the importer must orient the closed surface out.
CUBE_FACES = [(0, 2, 1), (1, 2, 3), (4, 5, 6), (5, 7, 6), (0, 1, 4), (1, 5, 4),
              (2, 6, 3), (3, 6, 7), (0, 4, 2), (2, 4, 6), (1, 3, 5), (3, 7, 5)]


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def write_obj(path, vertices, faces):
    lines = [f"v {x} {y} {z}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    path.write_text("# written by test_terrain_import.py\n" + "\n".join(lines) + "\n")
    return path


def write_stl_binary(path, vertices, faces):
    data = bytearray(b"footfall test cube".ljust(80, b" "))
    data += struct.pack("<I", len(faces))
    for face in faces:
        a, b, c = (vertices[i] for i in face)
        data += struct.pack("<3f", *_cross(_sub(b, a), _sub(c, a)))
        for v in (a, b, c):
            data += struct.pack("<3f", *v)
        data += b"\0\0"
    path.write_bytes(bytes(data))
    return path


def write_stl_ascii(path, vertices, faces):
    lines = ["solid plane"]
    for face in faces:
        lines += ["  facet normal 0 0 0", "    outer loop"]
        lines += ["      vertex %g %g %g" % vertices[i] for i in face]
        lines += ["    endloop", "  endfacet"]
    path.write_text("\n".join(lines + ["endsolid plane"]) + "\n")
    return path


def import_mesh(mesh, out, separation, *options):
    code, stdout, err = run(["terrain", "import", mesh, "--separation", separation, *options,
                             "-o", out])
    assert code == EXIT_OK, err
    assert f"samples written to {out}" in err
    return read_ascii_terrain(out) if out.suffix != ".ffb" else read_binary_terrain(out)[2]


@pytest.fixture(scope="module")
def meshes(tmp_path_factory):
    d = tmp_path_factory.mktemp("meshes")
    return {
        "plane.obj": write_obj(d / "plane.obj", PLANE_VERTICES, PLANE_FACES),
        "plane.stl": write_stl_ascii(d / "plane.stl", PLANE_VERTICES, PLANE_FACES),
        "cube.obj": write_obj(d / "cube.obj", CUBE_VERTICES, CUBE_FACES),
        "cube.stl": write_stl_binary(d / "cube.stl", CUBE_VERTICES, CUBE_FACES),
    }


@pytest.fixture(scope="module")
def imported(meshes, tmp_path_factory):
    """Every mesh imported at S = 0.05, as samples."""
    d = tmp_path_factory.mktemp("imported")
    return {name: import_mesh(path, d / (name + ".txt"), 0.05) for name, path in meshes.items()}


AREA = {"plane.obj": 4, "plane.stl": 4, "cube.obj": 6, "cube.stl": 6}


@pytest.mark.parametrize("name", list(AREA))
def test_sample_count_is_about_density_times_area_over_s_squared(imported, name):
    expected = DENSITY * AREA[name] / 0.05 ** 2
    assert len(imported[name]) == pytest.approx(expected, rel=0.10)


@pytest.mark.parametrize("name", list(AREA))
def test_normals_are_unit_length(imported, name):
    for s in imported[name]:
        assert math.sqrt(s[3] ** 2 + s[4] ** 2 + s[5] ** 2) == pytest.approx(1, abs=1e-6)


@pytest.mark.parametrize("name", ["plane.obj", "plane.stl"])
def test_open_plane_samples_lie_on_it_facing_up(imported, name):
    for s in imported[name]:
        assert s[1] == 0 and abs(s[0]) <= 1 and abs(s[2]) <= 1
        assert s[3:] == (0, 1, 0)


def test_up_option_turns_an_open_surface_over(meshes, tmp_path):
    samples = import_mesh(meshes["plane.obj"], tmp_path / "down.txt", 0.1, "--up", "0,-1,0")
    assert samples and all(s[3:] == (0, -1, 0) for s in samples)


@pytest.mark.parametrize("name", ["cube.obj", "cube.stl"])
def test_cube_samples_lie_on_its_faces_with_outward_normals(imported, name):
    for s in imported[name]:
        p, n = s[:3], s[3:]
        assert max(abs(v) for v in p) == pytest.approx(0.5, abs=1e-6)
        assert sum(a * b for a, b in zip(p, n)) > 0  # outward
        face = max(range(3), key=lambda a: abs(p[a]))
        if sorted(abs(v) for v in p)[1] < 0.45:  # away from the edges, the face's own normal
            want = [0, 0, 0]
            want[face] = math.copysign(1, p[face])
            assert list(n) == pytest.approx(want, abs=1e-6)


def test_obj_and_stl_of_the_same_cube_give_the_same_samples(imported):
    assert imported["cube.obj"] == imported["cube.stl"]


@pytest.mark.parametrize("name", ["plane.obj", "cube.obj"])
def test_no_two_samples_are_closer_than_the_separation(imported, name):
    np = pytest.importorskip("numpy")
    points = np.array([s[:3] for s in imported[name]], dtype=np.float64)
    d2 = ((points[:, None, :] - points[None, :, :]) ** 2).sum(-1)
    np.fill_diagonal(d2, np.inf)
    assert math.sqrt(d2.min()) >= 0.05 * (1 - 1e-6)


def test_every_point_of_the_plane_is_near_a_sample(imported):
    np = pytest.importorskip("numpy")
    points = np.array([(s[0], s[2]) for s in imported["plane.obj"]])
    axis = np.linspace(-1, 1, 81)
    probes = np.array([(x, z) for x in axis for z in axis])
    d2 = ((probes[:, None, :] - points[None, :, :]) ** 2).sum(-1)
    assert math.sqrt(d2.min(axis=1).max()) <= COVERAGE * 0.05


def test_import_is_deterministic_and_info_agrees(meshes, tmp_path):
    a = tmp_path / "a.txt"
    b = tmp_path / "b.ffb"
    import_mesh(meshes["cube.stl"], a, 0.1)
    import_mesh(meshes["cube.stl"], b, 0.1)
    info = terrain_info(a)
    assert info == terrain_info(b)
    assert info["points"] == len(read_ascii_terrain(a))
    assert info["separation"] == pytest.approx(0.1, rel=0.25)
    c = tmp_path / "c.txt"
    import_mesh(meshes["cube.stl"], c, 0.1)
    assert c.read_bytes() == a.read_bytes()


def test_format_option_overrides_the_extension(meshes, tmp_path):
    out = tmp_path / "cube.txt"
    code, stdout, err = run(["terrain", "import", meshes["cube.obj"], "--separation", 0.1,
                             "--format", "binary", "-o", out])
    assert code == EXIT_OK, err
    assert out.read_bytes()[:4] == b"FFTB"


def test_missing_mesh_exits_66(tmp_path):
    code, out, err = run(["terrain", "import", tmp_path / "none.obj", "--separation", 0.1,
                          "-o", tmp_path / "t.txt"])
    assert code == EXIT_NOINPUT
    assert "none.obj" in err
    assert not (tmp_path / "t.txt").exists()


def test_directory_as_mesh_exits_66(tmp_path):
    code, out, err = run(["terrain", "import", tmp_path, "--separation", 0.1,
                          "-o", tmp_path / "t.txt"])
    assert code == EXIT_NOINPUT
    assert str(tmp_path) in err


@pytest.mark.parametrize(
    "name,content",
    [
        ("junk.obj", b"this is not a mesh\n"),
        ("junk.stl", bytes(range(256)) * 3),
        ("nofaces.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n"),
        ("degenerate.obj", b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n"),
        ("badindex.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99\n"),
        ("empty.stl", b""),
    ],
    ids=lambda v: v if isinstance(v, str) else None,
)
def test_unusable_mesh_exits_65_naming_the_file(tmp_path, name, content):
    mesh = tmp_path / name
    mesh.write_bytes(content)
    code, out, err = run(["terrain", "import", mesh, "--separation", 0.1,
                          "-o", tmp_path / "t.txt"])
    assert code == EXIT_DATA
    assert name in err
    assert not (tmp_path / "t.txt").exists()


@pytest.mark.parametrize("value", ["0", "-0.1"])
def test_separation_that_is_not_positive_is_refused(meshes, tmp_path, value):
    code, out, err = run(["terrain", "import", meshes["plane.obj"], "--separation", value,
                          "-o", tmp_path / "t.txt"])
    assert code in (EXIT_USAGE, EXIT_DATA)
    assert "separation" in err
    assert not (tmp_path / "t.txt").exists()


def test_separation_zero_exits_64_like_walk_options(meshes, tmp_path):
    code, out, err = run(["terrain", "import", meshes["plane.obj"], "--separation", "0",
                          "-o", tmp_path / "t.txt"])
    assert code == EXIT_USAGE
    assert "--separation" in err


@pytest.mark.parametrize("value", ["nan", "inf", "fine", ""])
def test_separation_that_is_not_a_number_exits_64(meshes, tmp_path, value):
    code, out, err = run(["terrain", "import", meshes["plane.obj"], "--separation", value,
                          "-o", tmp_path / "t.txt"])
    assert code == EXIT_USAGE
    assert "--separation" in err


def test_max_points_below_the_estimate_is_refused_naming_the_limit(meshes, tmp_path):
    code, out, err = run(["terrain", "import", meshes["plane.obj"], "--separation", 0.001,
                          "--max-points", 1000, "-o", tmp_path / "t.txt"])
    assert code == EXIT_DATA
    assert "1000" in err and "limit" in err
    assert not (tmp_path / "t.txt").exists()


def test_bad_up_vector_exits_64(meshes, tmp_path):
    code, out, err = run(["terrain", "import", meshes["plane.obj"], "--separation", 0.1,
                          "--up", "0,1", "-o", tmp_path / "t.txt"])
    assert code == EXIT_USAGE
    assert "--up" in err
