"""``brachia ship``: a trained run as a shipped policy, ``policies/<name>/``."""

from __future__ import annotations

import click
from rich.console import Console

from brachia_cli.commands.options import runs_dir_option
from brachia_cli.policy import runs

console = Console()


@click.command("ship")
@click.argument("run", metavar="RUN")
@click.option("--name", default=runs.DEFAULT_POLICY, show_default=True,
              help="folder under policies/ (a plain name); 'default' is what commands "
                   "without --policy run")
@click.option("--force", is_flag=True, help="replace an existing policies/NAME/")
@click.option("--notes", type=click.Path(dir_okay=False), default=None,
              help="a Markdown file put into the README (what was measured of the policy)")
@click.option("--lost-support-s", type=click.FloatRange(min=0), default=None,
              help="the policy runs with this swap on a lost support (s; 0 = off), "
                   "whatever it trained with; written to rules.yaml [default: as trained]")
@runs_dir_option()
def ship(run: str, name: str, force: bool, notes: str | None, lost_support_s: float | None,
         runs_dir: str | None) -> None:
    """Ship RUN (run directory, run name or checkpoint) as policies/NAME/: its checkpoint,
    config, metrics and code state, every input of its recipe (task and reward configs,
    the checkpoint a fine-tune started from), the actor exported to TorchScript and ONNX
    with their sidecars, the training figures, and a README with the commands that
    reproduce it from that folder and evaluate it. $BRACHIA_POLICIES names another folder
    than the repository's policies/.
    """
    from brachia_cli.provenance import commit
    from brachia_cli.release.ship import check_name, ship_policy

    check_name(name)  # before loading torch and the checkpoint
    shipped = ship_policy(run, name, force=force, runs_dir=runs_dir, commit=commit(),
                          notes=notes, lost_support_s=lost_support_s)
    for note in shipped.skipped:
        console.print(f"[yellow]not drawn:[/] {note}", highlight=False, soft_wrap=True)
    console.print(
        f"shipped iteration {shipped.iteration} of {shipped.source} as [bold]{shipped.path}[/] "
        f"({len(shipped.files)} files; see its README.md)", highlight=False, soft_wrap=True)
