"""The upper body's tracks in a walk (engine since e1579b6): a natural walk
whose rig declares nodes has "nodes" after "body" (name, role, an arm's
side, a knee's foot, keys). footfall.Walk reads them strictly, as the
engine's reader (engine/ff_walk_read.c) does and in its words, and writes
them back byte for byte; a walk without nodes has no "nodes" key, as
before."""

import json

import pytest

from conftest import footfall, parallel
from footfall import FootfallError, Key, NodeTrack, Rig, Track, Walk
from footfall.number import f32

HERO = {
    "name": "hero", "body": {"name": "hips", "pivot": [0, 1, 0]},
    "feet": [{"name": "L_ik", "rest": [0.1, 0, 0], "group": "L", "knee": {"name": "L_pole"}},
             {"name": "R_ik", "rest": [-0.1, 0, 0], "group": "R", "knee": {"name": "R_pole"}}],
    "step_length": 1.2,
    "pelvis": {"name": "pelvis"}, "chest": {"name": "chest"}, "head": {"name": "head"},
    "arms": [{"name": "L_arm", "side": "left"}, {"name": "R_arm", "side": "right"}],
}
DOG = {
    "name": "dog", "body": {"name": "dog_body", "pivot": [0, 0.6, 0]}, "body_mode": "aligned",
    "feet": [{"name": n, "rest": r, "group": n} for n, r in (
        ("LH", [0.15, 0, -0.4]), ("LF", [0.15, 0, 0.4]), ("RH", [-0.15, 0, -0.4]),
        ("RF", [-0.15, 0, 0.4]))],
    "step_length": 0.6, "pelvis": {"name": "dog_pelvis", "rest": [0, 0.62, -0.3]},
    "head": {"name": "dog_head"}, "shoulders": {"name": "dog_shoulders"},
    "tail": {"name": "dog_tail"},
}
DOG["feet"][1]["knee"] = {"name": "LF_pole"}
DOG["feet"][2]["knee"] = {"name": "RH_pole"}


@pytest.fixture(scope="module")
def rigs(tmp_path_factory):
    directory = tmp_path_factory.mktemp("noderigs")
    paths = {}
    for name, rig in (("hero", HERO), ("dog", DOG)):
        paths[name] = directory / f"{name}.json"
        paths[name].write_text(json.dumps(rig))
    return paths


def walk_text(terrain, rig, *options):
    return footfall(["walk", "--terrain", terrain, "--rig", rig, *options]).stdout


@pytest.fixture(scope="module")
def hero_text(terrains, rigs):
    return walk_text(terrains["hills"], rigs["hero"], "--steps", 6, "--turn", 5)


def test_walks_with_nodes_read_and_write_back_byte_for_byte(terrains, rigs, hero_text):
    cases = [(terrains["hills"], rigs["dog"], "--steps", 8, "--turn", -4),
             (terrains["hills"], rigs["hero"], "--steps", 3, "--key-tolerance", 0),
             (terrains["small"], rigs["hero"], "--steps", 40),  # ends early: warnings
             (terrains["hills"], rigs["hero"], "--steps", 0)]
    texts = [hero_text] + parallel(lambda case: walk_text(*case), cases)
    for text in texts:
        walk = Walk.from_json(text)
        assert walk.to_json().encode() == text
        assert Walk.from_json(text.decode()).to_json().encode() == text
        assert walk.nodes and all(isinstance(n, NodeTrack) and n.keys for n in walk.nodes)
        raw = json.loads(text)
        assert list(raw)[list(raw).index("body") + 1] == "nodes"
        assert [n.name for n in walk.nodes] == [n["name"] for n in raw["nodes"]]
    assert any(Walk.from_json(t).warnings for t in texts)


def test_the_nodes_are_the_rigs_in_its_order(hero_text, rigs, terrains):
    walk = Walk.from_json(hero_text)
    rig = Rig.load(rigs["hero"])
    assert [(n.name, n.role, n.side, n.foot) for n in walk.nodes] == \
        [(n.name, n.role, n.side, n.foot) for n in rig.nodes()] == [
            ("pelvis", "pelvis", None, None), ("chest", "chest", None, None),
            ("head", "head", None, None), ("L_arm", "arm", "left", None),
            ("R_arm", "arm", "right", None), ("L_pole", "knee", None, "L_ik"),
            ("R_pole", "knee", None, "R_ik")]
    assert [t.name for t in walk.tracks()] == ["L_ik", "R_ik", "hips", "pelvis", "chest", "head",
                                               "L_arm", "R_arm", "L_pole", "R_pole"]
    arm = walk.node("L_arm")
    raw = json.loads(hero_text)["nodes"][3]
    assert arm.frames() == [f32(k["frame"]) for k in raw["keys"]]
    assert arm.keys[0] == Key(f32(raw["keys"][0]["frame"]),
                              tuple(f32(v) for v in raw["keys"][0]["pos"]),
                              tuple(f32(v) for v in raw["keys"][0]["rot"]))
    with pytest.raises(KeyError):
        walk.node("L_ik")  # a foot, not a node
    dog = Walk.from_json(walk_text(terrains["hills"], rigs["dog"], "--steps", 4))
    assert [(n.role, n.foot) for n in dog.nodes] == [
        ("pelvis", None), ("head", None), ("shoulders", None), ("tail", None),
        ("knee", "LF"), ("knee", "RH")]


def test_walks_without_nodes_have_no_nodes_key(terrains, rigs, tmp_path):
    """A thesis walk keys no upper body (the templates' nodes neither), and a
    rig without nodes (the biped template with its nodes deleted) keys none:
    no "nodes" in the file, an empty list in the model, the bytes as
    before."""
    bare = json.loads(Rig.template("biped").to_json())
    for key in ("pelvis", "chest", "head", "arms"):
        del bare[key]
    for foot in bare["feet"]:
        del foot["knee"]
    (tmp_path / "bare.json").write_text(json.dumps(bare))
    for rig, options in ((rigs["hero"], ("--style", "thesis")), ("biped", ("--style", "thesis")),
                         ("quadruped", ("--style", "thesis")), (tmp_path / "bare.json", ())):
        text = walk_text(terrains["hills"], rig, "--steps", 3, *options)
        assert b'"nodes"' not in text
        walk = Walk.from_json(text)
        assert walk.nodes == [] and walk.to_json().encode() == text
        assert len(walk.tracks()) == len(walk.feet) + 1
        with pytest.raises(KeyError):
            walk.node("pelvis")


@pytest.mark.parametrize("kind", ["biped", "quadruped", "hexapod", "spider"])
def test_a_template_walk_keys_every_node_the_template_declares(terrains, kind):
    """The template walks (natural, the default) with a track for each of
    its nodes, in the rig's order, each with keys, read and written back
    byte for byte."""
    terrain = terrains["hills"] if kind in ("biped", "quadruped") else terrains["fine"]
    text = walk_text(terrain, kind, "--steps", 6)
    walk = Walk.from_json(text)
    assert walk.to_json().encode() == text
    declared = Rig.template(kind).nodes()
    assert sum(n.role == "knee" for n in declared) == len(walk.feet)
    assert [(n.name, n.role, n.side, n.foot) for n in walk.nodes] == \
        [(n.name, n.role, n.side, n.foot) for n in declared]
    assert all(n.keys for n in walk.nodes) and walk.steps_done == 6, walk.warnings


SPEC = """\
{
  "format": "footfall.walk",
  "version": 1,
  "terrain": "%s",
  "rig": "hero",
  "fps": 24,
  "start_frame": 1,
  "end_frame": 2,
  "steps_done": 0,
  "rotation_order": "xyz",
  "style": "natural",
  "interpolation": "linear",
  "key_tolerance": 0.001,
  "steps": [],
  "feet": [
    {"name": "L_ik", "keys": [
      {"frame": 1, "pos": [0.1, 0, 0], "rot": [0, 0, 0]}
    ]}
  ],
  "body": {"name": "hips", "keys": [
      {"frame": 1, "pos": [0, 1, 0], "rot": [0, 0, 0]},
      {"frame": 2, "pos": [0, 1, 0.01], "rot": [0, 1.5, 0]}
    ]},
  "nodes": [
    {"name": "pelvis", "role": "pelvis", "keys": [
      {"frame": 1, "pos": [0, 1, 0], "rot": [0, 0, 0]},
      {"frame": 2, "pos": [0, 1, 0.01], "rot": [0.5, -4, 0.25]}
    ]},
    {"name": "L_arm", "role": "arm", "side": "left", "keys": [
      {"frame": 1, "pos": [0.18, 1.45, 0], "rot": [-15, 0, 0]}
    ]},
    {"name": "L_pole", "role": "knee", "foot": "L_ik", "keys": [
      {"frame": 1, "pos": [0.1, 0.5, 0.5], "rot": [0, 0, 0]}
    ]}
  ],
  "warnings": []
}
""" % ("ab" * 32)


def test_the_specs_layout_reads_and_writes_back_in_both(tmp_path):
    """The walk-format's layout, written by hand: the model writes it back
    to the byte, and so does the engine's reader and writer (footfall
    export --format json)."""
    walk = Walk.from_json(SPEC)
    assert [(n.name, n.role, n.side, n.foot, len(n.keys)) for n in walk.nodes] == [
        ("pelvis", "pelvis", None, None, 2), ("L_arm", "arm", "left", None, 1),
        ("L_pole", "knee", None, "L_ik", 1)]
    assert walk.node("pelvis").keys[1].rot == (0.5, -4.0, 0.25)
    assert walk.to_json() == SPEC
    path = tmp_path / "spec.json"
    path.write_text(SPEC)
    assert footfall(["export", path, "--format", "json"]).stdout.decode() == SPEC


def test_a_walk_with_nodes_made_in_code_is_what_the_engine_reads(tmp_path):
    walk = Walk.from_json(SPEC)
    made = Walk(terrain=walk.terrain, rig="hero", fps=24, start_frame=1, end_frame=2,
                steps_done=0, steps=[], feet=walk.feet, body=walk.body, style="natural",
                key_tolerance=0.001,
                nodes=[NodeTrack("pelvis", [(1, (0, 1, 0), (0, 0, 0)),
                                            Key(2, (0, 1, 0.01), (0.5, -4, 0.25))], "pelvis"),
                       NodeTrack("L_arm", [(1, [0.18, 1.45, 0], (-15, 0, 0))], "arm", "left"),
                       NodeTrack("L_pole", [(1, (0.1, 0.5, 0.5), (0, 0, 0))], "knee",
                                 foot="L_ik")])
    assert made.to_json() == SPEC
    assert Walk.from_json(SPEC) == Walk.from_json(made.to_json())
    made.nodes = []
    text = made.to_json()
    assert '"nodes"' not in text and '"body": {"name": "hips", "keys": [' in text
    assert text.endswith('    ]},\n  "warnings": []\n}\n')


def spec_with(change):
    raw = json.loads(SPEC)
    change(raw)
    return json.dumps(raw, indent=1)


def node(n, **fields):
    """A change setting fields of nodes[n] (None deletes the field)."""
    def change(raw):
        for key, value in fields.items():
            if value is None:
                del raw["nodes"][n][key]
            else:
                raw["nodes"][n][key] = value
    return change


def nodes(value):
    def change(raw):
        raw["nodes"] = value(raw["nodes"]) if callable(value) else value
    return change


ORDER = ("out of order (one of each, pelvis, chest, head, shoulders, tail, then the arms and "
         "the knees)")
BAD = [
    (nodes({}), "nodes: expected an array"),
    (nodes([]), "nodes: empty (a walk without nodes leaves it out)"),
    (nodes(lambda n: n * 30), "nodes: 90 entries, more than the limit of 77"),
    (nodes(lambda n: n[:1] + ["arm"]), "nodes[1]: expected an object"),
    (node(0, role="spine"), "nodes[0].role: expected pelvis, chest, head, shoulders, tail, arm "
                            "or knee"),
    (node(0, role=None), "nodes[0].role: expected pelvis, chest, head, shoulders, tail, arm or "
                         "knee"),
    (node(0, role=3), "nodes[0].role: expected pelvis, chest, head, shoulders, tail, arm or "
                      "knee"),
    (nodes(lambda n: [n[1], n[0]]), f"nodes[1].role: 'pelvis' {ORDER}"),
    (nodes(lambda n: [n[0], dict(n[0], name="p2")]), f"nodes[1].role: 'pelvis' {ORDER}"),
    (nodes(lambda n: [n[2], n[1]]), f"nodes[1].role: 'arm' {ORDER}"),
    (node(0, colour="red"), "nodes[0]: 'colour' is not a walk field"),
    (node(0, side="left"), "nodes[0]: 'side' is not a walk field"),
    (node(1, foot="L_ik"), "nodes[1]: 'foot' is not a walk field"),
    (node(2, side="left"), "nodes[2]: 'side' is not a walk field"),
    (node(0, name=7), "nodes[0].name: expected a string"),
    (node(0, name="pel vis"), "nodes[0].name: 'pel vis' is not a valid name (1 to 63 letters, "
                              "digits, '_', ':' or '|', not starting with a digit)"),
    (node(0, name="hips"), "nodes[0].name: 'hips' already names a foot, the body or a node"),
    (node(1, name="L_ik"), "nodes[1].name: 'L_ik' already names a foot, the body or a node"),
    (node(2, name="pelvis"), "nodes[2].name: 'pelvis' already names a foot, the body or a "
                             "node"),
    (node(1, side="up"), 'nodes[1].side: expected "left" or "right"'),
    (node(1, side=["left"]), 'nodes[1].side: expected "left" or "right"'),
    (nodes(lambda n: n[:1] + [dict(n[1], name=f"a{i}") for i in range(9)]),
     "nodes[9]: more than 8 arms"),
    (node(2, foot="R_ik"), "nodes[2].foot: expected the name of one of the feet"),
    (node(2, foot=None), None),  # missing: the engine says "missing", the model "is missing"
    (nodes(lambda n: n + [dict(n[2], name="L_pole2")]),
     "nodes[3].foot: 'L_ik' out of order (the knees come in the feet's order, one each)"),
    (node(0, keys={}), "nodes[0].keys: expected an array"),
    (node(1, keys=[{"frame": 1, "pos": [0, 0], "rot": [0, 0, 0]}]),
     "nodes[1].keys[0].pos: expected an array of 3 numbers"),
    (node(1, keys=[{"frame": 1, "pos": [0, 0, 2e9], "rot": [0, 0, 0]}]),
     "nodes[1].keys[0].pos[2]: 2e+09 is outside [-1e+09, 1e+09]"),
    (node(2, keys=[{"frame": 5e6, "pos": [0, 0, 0], "rot": [0, 0, 0]}]),
     "nodes[2].keys[0].frame: 5000000 is outside [-4000000, 4000000]"),
    (node(0, keys=[{"frame": 1, "pos": [0, 0, 0], "rot": [0, 4e7, 0]}]),
     "nodes[0].keys[0].rot[1]: 40000000 is outside [-36000360, 36000360]"),
    (node(0, keys=[{"frame": 1, "pos": [0, 0, 0], "rot": [0, 0, 0], "scale": 1}]),
     "nodes[0].keys[0]: 'scale' is not a walk field"),
]


@pytest.mark.parametrize("change,words", BAD)
def test_bad_nodes_are_refused_by_both_naming_the_field(tmp_path, change, words):
    text = spec_with(change)
    path = tmp_path / "walk.json"
    path.write_text(text)
    engine = footfall(["export", path, "--format", "json"], check=False)
    assert engine.returncode == 65, engine.stderr.decode()
    with pytest.raises(FootfallError) as e:
        Walk.from_json(text, str(path))
    assert e.value.code == "bad_input"
    if words is None:
        assert e.value.message == f"{path}: nodes[2].foot: is missing"
        assert engine.stderr.decode() == f"footfall: {path}: nodes[2].foot: expected the name " \
                                         "of one of the feet\n"
        return
    assert e.value.message == f"{path}: {words}"
    assert engine.stderr.decode() == f"footfall: {e.value.message}\n"


@pytest.mark.parametrize("changes,words", [
    (dict(nodes=[Track("pelvis", [])]), "walk: nodes[0]: expected a NodeTrack"),
    (dict(nodes=[NodeTrack("p", [], "spine")]), "walk: nodes[0].role: 'spine' is not one of"),
    (dict(nodes=[NodeTrack("p", [], "pelvis", side="left")]),
     "walk: nodes[0].side: only an arm has a side"),
    (dict(nodes=[NodeTrack("a", [], "arm")]), "walk: nodes[0].side: None: an arm's is"),
    (dict(nodes=[NodeTrack("k", [], "knee", foot="R")]),
     "walk: nodes[0].foot: 'R' is not one of the walk's feet"),
    (dict(nodes=[NodeTrack("a", [], "arm", "left"), NodeTrack("p", [], "pelvis")]),
     f"walk: nodes[1].role: 'pelvis' {ORDER}"),
    (dict(nodes=[NodeTrack("p", [(1, (0, 0), (0, 0, 0))], "pelvis")]),
     "walk: nodes[0].keys[0].pos: expected (x, y, z)"),
    (dict(nodes="pelvis"), "walk: nodes: expected a list"),
])
def test_a_walk_with_nodes_its_readers_would_refuse_is_not_written(changes, words):
    walk = Walk.from_json(SPEC)
    for key, value in changes.items():
        setattr(walk, key, value)
    with pytest.raises(FootfallError) as e:
        walk.to_json()
    assert e.value.code == "bad_input" and e.value.message.startswith(words), e.value.message
