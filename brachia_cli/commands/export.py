"""``brachia export``: a trained actor as a TorchScript or ONNX file for deployment."""

from __future__ import annotations

from pathlib import Path

import click
from rich.console import Console

from brachia_cli.commands.options import policy_option, runs_dir_option
from brachia_cli.policy.export import FORMATS, default_export_path, export_policy, sidecar_path

console = Console()


@click.command("export")
@policy_option("policy_name", metavar="RUN_OR_CHECKPOINT")
@click.option(
    "--format", "fmt", type=click.Choice(list(FORMATS)), required=True, help="Model file format."
)
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Model file to write; default: policy.pt / policy.onnx next to the checkpoint "
    "(for a committed run or shipped policy: in RUNS_DIR/NAME/).",
)
@runs_dir_option()
def export(policy_name: str | None, fmt: str, output: Path | None, runs_dir: str | None) -> None:
    """Export a policy's actor: raw (N, 27) observations in, (N, 10) actions out.

    The observation normaliser is inside the model. A sidecar <model>.json next to it holds
    joint order, observation layout, action scale, default pose and the source checkpoint.
    """
    from brachia_cli.policy import runs
    from brachia_cli.policy.load import load_policy
    from brachia_cli.robot.model import load_robot

    robot = load_robot()
    policy = load_policy(policy_name, robot, runs_dir)
    if output is None:
        output = default_export_path(policy.path, fmt)
        if runs.is_read_only(policy.path):  # never into the repository's committed runs
            output = runs.writable_run_dir(policy.path, runs_dir) / output.name
    out = export_policy(policy, output, fmt, robot)
    console.print(
        f"wrote [bold]{out}[/] ({fmt}, iteration {policy.iteration} of {policy.path}) "
        f"and its sidecar {sidecar_path(out)}",
        highlight=False,
        soft_wrap=True,
    )
