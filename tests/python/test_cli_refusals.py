"""What the Python command refuses as the C command does (issue 15): an
output whose extension names no format is refused before the farm is asked,
with the C command's words."""
from conftest import footfall, pyfootfall


def test_walk_refuses_an_extension_naming_no_format_as_the_c_command(farm, terrains,
                                                                      tmp_path):
    # walk.ma once got JSON, exit 0
    out = tmp_path / "walk.ma"
    args = ["walk", "--terrain", terrains["small"], "--rig", "biped", "--steps", 2, "-o", out,
            "--server", farm.endpoint]
    py = pyfootfall(args)
    c = footfall(args, check=False)
    assert (py.returncode, py.stdout, py.stderr) == (c.returncode, c.stdout, c.stderr)
    assert py.returncode == 64 and py.stdout == b"" and not out.exists()
    assert f"-o {out}: the extension '.ma' names no format Footfall writes".encode() in py.stderr
    # with --format, any name
    assert pyfootfall(args + ["--format", "mel"]).returncode == 0
    assert out.read_bytes().startswith(b"// Footfall")


def test_a_misspelt_command_or_option_gets_the_c_commands_guess():
    for args in (["wlak"], ["xyzzy"], ["walk", "--stpes", "4"], ["walk", "--bogus"],
                 ["walk", "--step-lenght=1", "--terrain", "t", "--rig", "biped"],
                 ["query", "--terain", "t"]):
        py, c = pyfootfall(args), footfall(args, check=False)
        assert (py.returncode, py.stdout, py.stderr) == (c.returncode, c.stdout, c.stderr), args
    assert b"did you mean 'walk'?" in pyfootfall(["wlak"]).stderr
    assert b"did you mean --steps?" in pyfootfall(["walk", "--stpes", "4"]).stderr


def test_help_takes_a_page_by_its_dashed_name():
    assert pyfootfall(["help", "rig-template"]).stdout == pyfootfall(["help", "rig",
                                                                       "template"]).stdout
