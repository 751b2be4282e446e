"""``brachia render``: snapshot strip (and optionally a video) of an episode trace."""

from __future__ import annotations

from pathlib import Path

import click
from rich.console import Console

console = Console()


def _parse_size(ctx, param, value: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in value.lower().split("x"))
    except ValueError:
        raise click.BadParameter(f"expected WIDTHxHEIGHT like 320x240, got {value!r}") from None
    return width, height


@click.command("render")
@click.argument("trace", type=click.Path(dir_okay=False, path_type=Path), metavar="TRACE.npz")
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="Snapshot strip to write (.png).",
)
@click.option(
    "--video",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Also write a real-time video: .mp4 (H.264 via imageio-ffmpeg) or .gif.",
)
@click.option(
    "--frames",
    type=click.IntRange(min=1, max=40),
    default=6,
    show_default=True,
    help="Snapshots in the strip, evenly spaced over the episode.",
)
@click.option(
    "--fps",
    type=click.FloatRange(min=1, max=120),
    default=25,
    show_default=True,
    help="Video frame rate.",
)
@click.option(
    "--size",
    default="320x240",
    show_default=True,
    callback=_parse_size,
    help="Size of one frame, WIDTHxHEIGHT pixels.",
)
def render(
    trace: Path, output: Path, video: Path | None, frames: int, fps: float, size: tuple[int, int]
) -> None:
    """Render an episode trace (from `brachia eval --traces DIR`) offscreen with MuJoCo.

    The robot is drawn from the side, the camera following the torso; hooks are green
    while they hold a bar. Works without a display or GPU (MUJOCO_GL=egl, Mesa's
    software rasteriser; see docs/rendering.md).

    \b
      brachia render traces/episode_000.npz -o snap.png --frames 8
      brachia render traces/episode_000.npz -o snap.png --video episode.mp4
    """
    import os

    from brachia_cli.analysis.trace_io import load_trace
    from brachia_cli.errors import BrachiaError

    data = load_trace(trace)
    try:
        from brachia_cli.analysis.render import render_strip, render_video
    except Exception as exc:  # e.g. MUJOCO_GL=osmesa without libOSMesa breaks `import mujoco`
        backend = os.environ.get("MUJOCO_GL", "")
        raise BrachiaError(
            f"MuJoCo cannot load its OpenGL backend (MUJOCO_GL={backend!r}): "
            f"{type(exc).__name__}: {exc}; unset MUJOCO_GL to use EGL"
        ) from None
    strip = render_strip(data, output, frames=frames, size=size)
    where = " (in a subprocess)" if strip.isolated else ""
    gl = f", {strip.gl_renderer}" if strip.gl_renderer else ""
    console.print(
        f"[green]wrote[/] {strip.path}: {strip.frames} frames of {size[0]}x{size[1]} "
        f"(MUJOCO_GL={strip.backend}{gl}{where}, {strip.ms_per_frame:.0f} ms per frame)",
        soft_wrap=True,
        highlight=False,
    )
    if video is not None:
        clip = render_video(data, video, fps=fps, size=size)
        note = ""
        if clip.path != video:
            note = f" [yellow](no video encoder for {video.suffix}: wrote a GIF instead)[/]"
        console.print(
            f"[green]wrote[/] {clip.path}: {clip.format.upper()} via {clip.encoder}, "
            f"{clip.frames} frames at {fps:g} fps{note}",
            soft_wrap=True,
            highlight=False,
        )
