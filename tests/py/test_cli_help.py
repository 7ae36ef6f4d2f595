"""`dotcal --help` lists every command on one whole line, and every option
of every command explains itself."""

from __future__ import annotations

import click
import pytest
from click.testing import CliRunner

from dotcal import __version__, _native
from dotcal.cli import main


def test_top_level_help_lists_each_command_on_one_untruncated_line() -> None:
    result = CliRunner().invoke(main, ["--help"], terminal_width=100)
    assert result.exit_code == 0
    lines = result.output.split("Commands:")[1].strip().splitlines()
    names = [line.split()[0] for line in lines]
    assert names == sorted(main.commands)
    for line in lines:
        summary = line.split(maxsplit=1)[1]
        assert not summary.endswith("..."), line
        assert len(summary) > 15, line


def test_version() -> None:
    result = CliRunner().invoke(main, ["--version"])
    assert result.exit_code == 0
    assert result.output.strip() == (
        f"dotcal {__version__} (wire protocol {_native.PROTOCOL_VERSION},"
        f" calibration record {_native.CALIB_VERSION})"
    )
    assert _native.PROTOCOL_VERSION >= 1 and _native.CALIB_VERSION >= 1


@pytest.mark.parametrize("name", sorted(main.commands))
def test_every_option_has_help(name: str) -> None:
    command = main.commands[name]
    result = CliRunner().invoke(main, [name, "--help"])
    assert result.exit_code == 0, result.output
    for param in command.params:
        if isinstance(param, click.Option) and param.name != "help":
            assert param.help and len(param.help) > 8, f"{name} {param.opts}: no help"
