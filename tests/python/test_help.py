"""Every ``--help`` renders and reads right; ``blucy config`` is commented; messages give their values."""

from __future__ import annotations

import re
import tomllib

import pytest
import typer
from typer.testing import CliRunner

import blucy
from blucy import Config
from blucy.cli import app
from blucy.config_doc import COMMENTS, keys

runner = CliRunner()


def _commands() -> list[list[str]]:
    """The argument paths of every command and group of the app (``[]``, ``["simulate"]``, ...)."""
    root = typer.main.get_command(app)
    paths: list[list[str]] = []

    def walk(cmd: object, path: list[str]) -> None:
        paths.append(path)
        for name, sub in getattr(cmd, "commands", {}).items():
            walk(sub, [*path, name])

    walk(root, [])
    return paths


COMMANDS = _commands()


def _help(path: list[str]) -> str:
    res = runner.invoke(app, [*path, "--help"], env={"COLUMNS": "200", "NO_COLOR": "1"})
    assert res.exit_code == 0, res.output
    return res.output


def test_the_command_tree_is_complete():
    names = {" ".join(p) for p in COMMANDS}
    assert {"simulate", "compare", "mission", "mission show", "mission convert", "params", "config"} <= names
    assert {"montecarlo", "bench"} <= names


@pytest.mark.parametrize("path", COMMANDS, ids=[" ".join(p) or "blucy" for p in COMMANDS])
def test_every_help_renders_without_markup_leftovers(path):
    text = _help(path)
    assert "Usage:" in text
    assert "``" not in text, "reST double backquotes in a help text"
    # Rich markup eats "[word]": a help text that ends in " ." or has "  ." lost a bracketed word.
    assert not re.search(r"\w \.(\s|$)", text), text


def test_fail_thruster_help_keeps_its_table_name():
    text = " ".join(_help(["simulate"]).split())
    assert "[[scenario.thruster_failures]]" in text


@pytest.mark.parametrize("path", [["compare"], ["config"]])
def test_case_help_offers_only_what_is_accepted(path):
    text = _help(path)
    line = next(ln for ln in text.splitlines() if "--case" in ln)
    assert "both" not in line
    res = runner.invoke(app, [*path, "--case", "both"])
    assert res.exit_code == 2


def test_mission_show_says_plotting_needs_the_option():
    assert "--plot" in " ".join(_help(["mission"]).split())


def test_config_is_commented_like_params_and_reads_back():
    for case in (1, 2, 3):
        res = runner.invoke(app, ["config", "--case", str(case)])
        assert res.exit_code == 0
        text = res.output
        lines = text.splitlines()
        for i, line in enumerate(lines):
            if re.match(r"^[A-Za-z0-9_]+\s*=", line):
                assert lines[i - 1].startswith("#"), f"no comment above {line!r}"
        missing = [k for k in keys(text) if k not in COMMENTS]
        assert not missing, f"add a comment for {missing} to python/blucy/config_doc.py"
        assert Config.from_toml(text) == blucy.case_config(case)
        assert tomllib.loads(text)  # still plain TOML
        assert "[s]" in text and "[m/s]" in text


def test_a_refused_value_names_the_values_and_where_they_came_from(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text("[sim]\ndt = 0.1\n")
    with pytest.raises(blucy.ParameterError) as info:
        blucy.load_config(path)
    msg = str(info.value)
    assert f"{path}:2" in msg
    assert f"sim.dt = 0.1 in {path}" in msg
    assert "sim.control_period = 0.05 by default" in msg
    with pytest.raises(blucy.ParameterError) as info:
        blucy.simulate(case=1, dt=0.1)
    assert "sim.dt = 0.1 from an override" in str(info.value)
    assert "sim.control_period = 0.05" in str(info.value)


# Rich reads "[word]" (a lowercase letter, "#", "/" or "@" after "[") as a style tag and drops it, so a help
# text that names a configuration table must escape its bracket ("\\[scenario.waves]").
_TAG = re.compile(r"(?<!\\)\[[a-z#/@]")


def _help_texts() -> list[tuple[str, str]]:
    root = typer.main.get_command(app)
    texts: list[tuple[str, str]] = []

    def walk(cmd: object, path: str) -> None:
        texts.append((path or "blucy", getattr(cmd, "help", None) or ""))
        for param in getattr(cmd, "params", []):
            texts.append((f"{path} {'/'.join(param.opts)}", getattr(param, "help", None) or ""))
        for name, sub in getattr(cmd, "commands", {}).items():
            walk(sub, f"{path} {name}".strip())

    walk(root, "")
    return texts


def test_no_help_text_has_a_bracket_rich_would_eat():
    eaten = [(where, text) for where, text in _help_texts() if _TAG.search(text)]
    assert not eaten, eaten


@pytest.mark.parametrize(
    ("command", "table"),
    [
        (["simulate"], "[scenario.waves]"),
        (["simulate"], "[scenario.current]"),
        (["simulate"], "[scenario.sensors]"),
        (["simulate"], "[sim] decimation"),
    ],
)
def test_bracketed_table_names_survive_rendering(command, table):
    res = runner.invoke(app, [*command, "--help"], env={"COLUMNS": "2000", "NO_COLOR": "1"})
    assert res.exit_code == 0, res.output
    assert table in res.output


TOP_LEVEL = [info.name for info in app.registered_commands if info.name]


@pytest.mark.parametrize("name", TOP_LEVEL)
@pytest.mark.parametrize("tail", [["--help"], ["--no-such-option"], ["--debug", "--help"]])
def test_the_one_command_app_answers_as_the_whole_app(name: str, tail: list[str]) -> None:
    # `blucy NAME ...` runs on an application holding only NAME (a shorter start-up); its help, its
    # errors and its exit status must be the whole application's.
    from blucy.cli import _app_for

    single = _app_for(["blucy", name, *tail])
    assert single is not app
    env = {"COLUMNS": "200", "NO_COLOR": "1"}
    whole = runner.invoke(app, [name, *tail], env=env)
    alone = runner.invoke(single, [name, *tail], env=env)
    assert (alone.exit_code, alone.output) == (whole.exit_code, whole.output)


@pytest.mark.parametrize("argv", [[], ["--help"], ["mission", "--help"], ["simulat"], ["--debug"]])
def test_anything_but_a_top_level_command_runs_on_the_whole_app(argv: list[str]) -> None:
    from blucy.cli import _app_for

    assert _app_for(["blucy", *argv]) is app
