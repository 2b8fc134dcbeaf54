"""The command line: help for every sub-command, clear errors, no tracebacks."""

import json
import subprocess
import sys

import pytest

from StackMold import cli

SUBCOMMANDS = ["plan", "verify", "build", "demo", "materials", "examples"]


def run(*argv):
    return subprocess.run([sys.executable, "-m", "StackMold", *argv], capture_output=True, text=True, timeout=600)


def test_help_lists_subcommands():
    r = run("--help")
    assert r.returncode == 0
    for s in SUBCOMMANDS:
        assert s in r.stdout


@pytest.mark.parametrize("sub", SUBCOMMANDS)
def test_each_subcommand_has_help(sub, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main([sub, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: stackmold " + sub)


def test_materials_lists_the_library(capsys):
    assert cli.main(["materials"]) == 0
    out = capsys.readouterr().out
    for name in ("resin_black", "resin_white", "silicone_blue", "silicone_red", "silicone_green", "plaster", "beeswax"):
        assert name in out
    assert cli.main(["materials", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["beeswax"]["dissolvable"] is True


def test_user_materials_file(tmp_path, capsys):
    f = tmp_path / "mine.toml"
    f.write_text('[jesmonite]\nkind = "plaster"\ncolor = "#ddccbb"\ndensity_g_per_ml = 1.8\ncure_minutes = 45\n')
    assert cli.main(["materials", "--materials", str(f)]) == 0
    assert "jesmonite" in capsys.readouterr().out
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert cli.main(["materials", "--materials", str(bad)]) == 2
    assert "not valid JSON" in capsys.readouterr().err


@pytest.mark.parametrize("argv, words", [
    (["plan"], "no input given"),
    (["plan", "model.stl"], "has no material"),
    (["plan", "model.stl:unobtainium"], "unknown material"),
    (["plan", "--example", "four-layer-ab", "--thickness", "0"], "not positive"),
    (["plan", "--example", "four-layer-ab", "--thickness", "-2"], "not positive"),
    (["verify", "/nonexistent/plan.json"], "cannot read"),
])
def test_user_errors_are_clear(argv, words):
    r = run(*argv)
    assert r.returncode != 0
    assert words in r.stderr
    assert "Traceback" not in r.stderr
