"""--help on every command, and the usage errors: unknown commands and
options, missing values (exit 64, a message naming what was wrong)."""

import pytest

from cli_helpers import EXIT_CANTCREAT, EXIT_OK, EXIT_USAGE, run, run_bytes

# (command words, the page's usage line)
PAGES = [
    ([], "Usage: footfall COMMAND [OPTIONS]"),
    (["walk"], "Usage: footfall walk --terrain T --rig R"),
    (["query"], "Usage: footfall query --terrain T"),
    (["terrain"], "Usage: footfall terrain info FILE"),
    (["terrain", "info"], "Usage: footfall terrain info FILE"),
    (["terrain", "gen"], "Usage: footfall terrain gen KIND"),
    (["terrain", "import"], "Usage: footfall terrain import MESH --separation S"),
    (["terrain", "convert"], "Usage: footfall terrain convert IN OUT"),
    (["rig"], "Usage: footfall rig template KIND"),
    (["rig", "template"], "Usage: footfall rig template KIND"),
]

# Commands that parse options, with arguments that would otherwise be valid
# enough to reach option parsing.
OPTION_COMMANDS = [
    ["walk"],
    ["query"],
    ["terrain", "info"],
    ["terrain", "gen"],
    ["terrain", "import"],
    ["terrain", "convert"],
    ["rig", "template"],
]


def _id(words):
    return " ".join(words) or "footfall"


@pytest.fixture(scope="module")
def help_pages():
    """The --help output of every page, by command words."""
    pages = {}
    for words, _ in PAGES:
        code, out, err = run(words + ["--help"])
        pages[_id(words)] = (code, out, err)
    return pages


@pytest.mark.parametrize("words,usage", PAGES, ids=[_id(w) for w, _ in PAGES])
def test_help_exits_0_and_prints_the_usage_line(help_pages, words, usage):
    code, out, err = help_pages[_id(words)]
    assert code == EXIT_OK, err
    assert usage in out
    assert err == ""


@pytest.mark.parametrize("words", [[], ["terrain", "gen"]], ids=_id)
def test_short_h_prints_the_same_page(help_pages, words):
    assert run(words + ["-h"]) == help_pages[_id(words)]


@pytest.mark.parametrize("words,usage", PAGES[1:], ids=[_id(w) for w, _ in PAGES[1:]])
def test_help_command_prints_the_same_page_as_dash_dash_help(help_pages, words, usage):
    code, out, err = run(["help"] + words)
    assert code == EXIT_OK, err
    assert out == help_pages[_id(words)][1]


def test_help_of_an_unknown_page_exits_64_naming_it():
    code, out, err = run(["help", "dance"])
    assert code == EXIT_USAGE
    assert "dance" in err


def test_footfall_alone_exits_64_with_the_usage_on_stderr():
    code, out, err = run([])
    assert code == EXIT_USAGE
    assert "Usage: footfall COMMAND" in err
    assert out == ""


def test_version_prints_the_version():
    code, out, err = run(["--version"])
    assert code == EXIT_OK
    assert out.startswith("footfall ") and out.strip().split()[1][0].isdigit()


@pytest.mark.parametrize("words", [["dance"], ["--dance"], ["Walk"]])
def test_unknown_command_exits_64_naming_it(words):
    code, out, err = run(words)
    assert code == EXIT_USAGE
    assert words[0] in err
    assert out == ""


@pytest.mark.parametrize("words", [["terrain", "melt"], ["rig", "build"]])
def test_unknown_subcommand_exits_64_naming_it(words):
    code, out, err = run(words)
    assert code == EXIT_USAGE
    assert words[1] in err


@pytest.mark.parametrize("words", [["terrain"], ["rig"]])
def test_command_group_alone_exits_64_with_its_usage(words):
    code, out, err = run(words)
    assert code == EXIT_USAGE
    assert "Usage: footfall " + words[0] in err


@pytest.mark.parametrize(
    "words,option",
    [(w, "--no-such-option") for w in OPTION_COMMANDS] + [(["walk"], "-Z"), (["query"], "-Z")],
    ids=lambda v: _id(v) if isinstance(v, list) else v,
)
def test_unknown_option_exits_64_naming_the_option(words, option):
    code, out, err = run(words + [option])
    assert code == EXIT_USAGE
    assert option in err
    assert "footfall " + " ".join(words) in err
    assert out == ""


@pytest.mark.parametrize("words", OPTION_COMMANDS, ids=_id)
def test_missing_output_value_exits_64_naming_the_option(words):
    code, out, err = run(words + ["-o"])
    assert code == EXIT_USAGE
    assert "-o needs a value" in err


@pytest.mark.parametrize(
    "words,option",
    [
        (["walk"], "--terrain"),
        (["walk"], "--rig"),
        (["walk"], "--steps"),
        (["query"], "--input"),
        (["terrain", "gen", "plane"], "--size"),
        (["terrain", "import", "x.obj"], "--separation"),
        (["terrain", "info", "x.ffb"], "--max-points"),
        (["rig", "template", "biped"], "--scale"),
    ],
)
def test_option_missing_its_value_exits_64_naming_the_option(words, option):
    code, out, err = run(words + [option])
    assert code == EXIT_USAGE
    assert f"{option} needs a value" in err


@pytest.mark.parametrize(
    "words",
    [
        ["terrain", "info", "x.ffb", "--size", "3"],  # a gen option
        ["terrain", "convert", "a", "b", "--separation", "1"],
        ["terrain", "gen", "plane", "--up", "0,1,0", "-o", "x.txt"],  # an import option
    ],
    ids=_id,
)
def test_option_of_another_terrain_subcommand_is_unknown_here(words):
    code, out, err = run(words)
    assert code == EXIT_USAGE
    assert "unknown option" in err


@pytest.mark.parametrize(
    "words,needle",
    [
        (["walk", "--rig", "biped"], "--terrain is required"),
        (["walk", "--terrain", "t.ffb"], "--rig is required"),
        (["query"], "--terrain is required"),
        (["terrain", "gen", "plane"], "-o OUT is required"),
        (["terrain", "gen"], "expected one KIND"),
        (["terrain", "import", "m.obj", "-o", "x.txt"], "--separation S is required"),
        (["terrain", "import", "m.obj", "--separation", "1"], "-o OUT is required"),
        (["terrain", "info"], "expected one FILE"),
        (["terrain", "info", "a", "b"], "expected one FILE"),
        (["terrain", "convert", "a"], "expected IN and OUT"),
        (["rig", "template"], "expected one KIND"),
        (["walk", "--terrain", "t", "--rig", "biped", "stray"], "unexpected argument 'stray'"),
        (["query", "--terrain", "t", "stray"], "unexpected argument 'stray'"),
    ],
    ids=lambda v: _id(v) if isinstance(v, list) else None,
)
def test_missing_or_extra_arguments_exit_64_saying_what(words, needle):
    code, out, err = run(words)
    assert code == EXIT_USAGE
    assert needle in err


@pytest.mark.parametrize(
    "words,option",
    [
        (["walk", "--terrain", "t", "--rig", "biped", "--format", "xml"], "--format"),
        (["terrain", "gen", "plane", "--format", "xml", "-o", "x"], "--format"),
        (["terrain", "gen", "donut", "-o", "x"], "donut"),
        (["rig", "template", "dragon"], "dragon"),
        (["terrain", "gen", "plane", "--size", "ten", "-o", "x"], "--size"),
        (["terrain", "gen", "plane", "--seed", "-3", "-o", "x"], "--seed"),
        (["terrain", "gen", "plane", "--max-points", "0", "-o", "x"], "--max-points"),
        (["query", "--terrain", "t", "--max-points", "many"], "--max-points"),
    ],
    ids=lambda v: _id(v) if isinstance(v, list) else None,
)
def test_malformed_option_value_exits_64_naming_it(words, option):
    code, out, err = run(words)
    assert code == EXIT_USAGE
    assert option in err


def test_help_to_a_full_stdout_exits_73():
    with open("/dev/full", "wb") as full:
        code, out, err = run_bytes(["walk", "--help"], stdout=full)
    assert code == EXIT_CANTCREAT
