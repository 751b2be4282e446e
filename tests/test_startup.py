"""Start-up stays light: `brachia --help` and friends import none of the heavy libraries
(their time is measured by lab/scripts/bench_startup.py, not asserted here), and Ctrl-C exits
quietly with 130."""

import json
import subprocess
import sys

import pytest
from click.testing import CliRunner

from brachia_cli.cli import EXIT_INTERRUPTED, cli

HEAVY = ("torch", "tensordict", "onnx", "onnxruntime", "mujoco", "pybullet", "rsl_rl",
         "matplotlib", "yourdfpy", "trimesh", "scipy")

PROBE = """
import json, sys
from brachia_cli.cli import cli
try:
    cli(sys.argv[1:], prog_name="brachia")
except SystemExit:
    pass
print(json.dumps(sorted(m for m in {heavy!r} if m in sys.modules)))
"""


@pytest.mark.parametrize("args", [["--help"], ["--version"], ["info"], ["info", "plugins"],
                                  ["info", "courses"], ["eval", "--episodes", "x"],
                                  ["train", "--help"], ["eval", "--help"], ["plot", "--help"],
                                  ["export", "--help"], ["design-course", "--list"]])
def test_light_commands_import_no_heavy_library(args):
    out = subprocess.run([sys.executable, "-c", PROBE.format(heavy=HEAVY), *args],
                         capture_output=True, text=True, check=True).stdout
    assert json.loads(out.strip().splitlines()[-1]) == []


def test_ctrl_c_inside_a_command_exits_130_without_a_traceback(monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("brachia_cli.plugins.available", interrupted)
    result = CliRunner().invoke(cli, ["info", "courses"])
    assert result.exit_code == EXIT_INTERRUPTED == 130
    assert "Traceback" not in result.output and "Aborted" not in result.output


@pytest.mark.parametrize("name", ["train", "ablate", "eval", "experiment flat400"])
def test_engine_options_list_their_choices_in_help(name):
    out = CliRunner().invoke(cli, [*name.split(), "--help"]).output
    assert "[mjx|mujoco|pybullet]" in out and "--engine TEXT" not in out
