"""Episode traces: recorded from the MuJoCo engine, saved and read back, plotted, rendered."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from brachia_cli.analysis import render
from brachia_cli.analysis.trace_io import (
    TRACE_KEYS,
    base_pitch,
    load_trace,
    record_trace,
    save_trace,
    trace_course,
)
from brachia_cli.analysis.traces import plot_energy_pitch, plot_torso_positions
from brachia_cli.cli import cli
from brachia_cli.course.resolve import resolve_course
from brachia_cli.engines import make_engine
from brachia_cli.errors import BrachiaError

STEPS = 50
BAR_HEIGHT = 2.0  # hw4's bars
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def trace(robot):
    """One second of a real MuJoCo episode on hw4: hanging from bar 0, both shoulders
    swinging the torso back and forth."""
    engine = make_engine("mujoco", robot, resolve_course("hw4"))
    engine.reset_hanging([0], 0, 0)
    swing = 0.5 * np.sin(np.linspace(0.0, 2.0 * np.pi, STEPS))
    targets = np.tile(robot.default_pose, (STEPS, 1))
    pitch = [robot.joint_names.index(j) for j in ("l_shoulder_pitch", "r_shoulder_pitch")]
    targets[:, pitch] += swing[:, None]
    recorded = record_trace(engine, STEPS, targets=targets, label="hw4 swing")
    engine.close()
    return recorded


def _head(trace: dict, n: int) -> dict:
    """The first ``n`` samples of a trace."""
    return {k: v[:n] if isinstance(v, np.ndarray) and v.ndim else v for k, v in trace.items()}


@pytest.fixture(scope="module")
def gl():
    reason = render.renderer_unavailable()
    if reason:
        pytest.skip(f"no offscreen OpenGL here: {reason}")


# --------------------------------------------------------------------------- format


def test_recorded_trace_has_every_key_with_its_shape(trace, robot):
    assert set(trace) == set(TRACE_KEYS)
    assert trace["base_pos"].shape == (STEPS, 3) and trace["base_quat"].shape == (STEPS, 4)
    assert trace["q"].shape == (STEPS, 10) and trace["hook_pos"].shape == (STEPS, 2, 3)
    assert trace["hook_engaged"].shape == (STEPS, 2) and trace["hook_engaged"].dtype == bool
    np.testing.assert_allclose(np.diff(trace["t"]), 0.02)  # one sample per policy step
    assert trace["hook_engaged"].all()  # hanging from bar 0 by both hooks
    assert np.ptp(trace["base_pos"][:, 0]) > 0.02  # it does swing
    # the paper's torso energy: linear kinetic plus potential relative to the bar
    m = robot.torso_mass
    expected = m * 9.81 * (trace["base_pos"][:, 2] - BAR_HEIGHT) + 0.5 * m * (
        trace["base_lin_vel"] ** 2
    ).sum(1)
    np.testing.assert_allclose(trace["energy"], expected)
    assert float(trace["energy_reference"]) == robot.energy_reference == -72.0


def test_trace_round_trips_through_npz(trace, tmp_path):
    path = save_trace(tmp_path / "episode_000.npz", **trace)
    loaded = load_trace(path)
    for key in TRACE_KEYS:
        if isinstance(loaded[key], str):
            assert loaded[key] == trace[key]
        else:
            np.testing.assert_array_equal(loaded[key], trace[key])
    assert loaded["energy_reference"] == -72.0 and loaded["label"] == "hw4 swing"
    assert loaded["engine"] == "mujoco"
    assert trace_course(loaded) == resolve_course("hw4")


def test_missing_key_names_the_file_and_the_key(trace, tmp_path):
    path = tmp_path / "old.npz"
    np.savez(path, **{k: np.asarray(v) for k, v in trace.items() if k != "energy"})
    with pytest.raises(BrachiaError, match=r"old\.npz: not a brachia trace: missing key 'energy'"):
        load_trace(path)


def test_bad_traces_are_refused_before_writing(trace, tmp_path):
    bad = {**trace, "q": trace["q"][:, :7]}
    with pytest.raises(BrachiaError, match=r"key 'q': shape must be \(T, 10\), got \(50, 7\)"):
        save_trace(tmp_path / "bad.npz", **bad)
    short = {**trace, "energy": trace["energy"][:-1]}
    with pytest.raises(BrachiaError, match="key 'energy': 49 samples, but 't' has 50"):
        save_trace(tmp_path / "bad.npz", **short)
    assert not (tmp_path / "bad.npz").exists()


def test_unreadable_trace_files_are_one_line_errors(tmp_path):
    junk = tmp_path / "junk.npz"
    junk.write_text("not a zip file")
    with pytest.raises(BrachiaError, match=r"junk\.npz: not a trace file"):
        load_trace(junk)
    with pytest.raises(BrachiaError, match=r"nope\.npz: trace file not found"):
        load_trace(tmp_path / "nope.npz")


def test_pitch_is_the_rotation_about_world_y():
    angle = 0.3
    about_y = np.array([np.cos(angle / 2), 0.0, np.sin(angle / 2), 0.0])
    about_z = np.array([np.cos(0.5), 0.0, 0.0, np.sin(0.5)])
    np.testing.assert_allclose(base_pitch(np.stack([about_y, about_z])), [angle, 0.0], atol=1e-12)


# --------------------------------------------------------------------------- plots


def test_both_trace_figures_write_pngs(trace, tmp_path):
    other = {**trace, "label": "hw4 swing, shifted", "base_pos": trace["base_pos"] + 0.1}
    positions = plot_torso_positions([trace, other], tmp_path / "positions.png")
    energy = plot_energy_pitch(trace, tmp_path / "energy.png")
    for path in (positions, energy):
        assert path.read_bytes()[:8] == PNG_MAGIC
        with Image.open(path) as image:
            assert image.width > 600 and image.height > 400


def test_plot_trace_command(trace, tmp_path):
    path = save_trace(tmp_path / "episode_000.npz", **trace)
    runner = CliRunner()
    result = runner.invoke(
        cli, ["plot", "trace", str(path), str(path), "-o", str(tmp_path / "p.png")]
    )
    assert result.exit_code == 0, result.output
    assert "hw4 swing" in result.output and (tmp_path / "p.png").is_file()
    result = runner.invoke(
        cli, ["plot", "trace", str(path), "--kind", "energy", "-o", str(tmp_path / "e.png")]
    )
    assert result.exit_code == 0, result.output
    result = runner.invoke(
        cli, ["plot", "trace", str(tmp_path / "nope.npz"), "-o", str(tmp_path / "x.png")]
    )
    assert result.exit_code == 2 and "nope.npz: trace file not found" in result.output


# --------------------------------------------------------------------------- rendering


def test_backend_is_chosen_at_mujoco_import():
    """MUJOCO_GL counts only when mujoco is first imported: brachia_cli.analysis.render sets it
    first where it can, and asks for a subprocess where mujoco came first."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    probe = (
        "import json, brachia_cli.analysis.render as r; print(json.dumps([r.gl_backend(), "
        "r.needs_subprocess()]))"
    )
    answers = []
    for first in ("", "import mujoco; "):
        out = subprocess.run(
            [sys.executable, "-c", first + probe],
            env=env,
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        answers.append(json.loads(out.strip().splitlines()[-1]))
    assert answers[0] == ["egl", False]
    assert answers[1][1] is True and answers[1][0] != "egl"


def test_render_strip_is_frames_side_by_side_and_not_blank(trace, tmp_path, gl):
    out = tmp_path / "strip.png"
    rendered = render.render_strip(trace, out, frames=3, size=(160, 120))
    assert rendered.path == out and rendered.frames == 3 and rendered.format == "png"
    assert rendered.isolated == render.needs_subprocess()
    with Image.open(out) as image:
        assert image.size == (3 * 160, 120)
        pixels = np.asarray(image.convert("RGB"), dtype=np.float64)
    assert pixels.var() > 0
    # the robot moves between frames: the three pictures differ
    a, b = pixels[:, 10:150], pixels[:, 330:470]
    assert np.abs(a - b).mean() > 0.1


def test_render_in_a_subprocess(trace, tmp_path, gl):
    rendered = render.render_strip(
        trace, tmp_path / "strip.png", frames=2, size=(160, 120), isolate=True
    )
    assert rendered.isolated and rendered.backend == render.requested_backend()
    with Image.open(rendered.path) as image:
        assert image.size == (320, 120)


def test_render_video_mp4(trace, tmp_path, gl):
    import imageio_ffmpeg

    rendered = render.render_video(_head(trace, 10), tmp_path / "clip.mp4", fps=50, size=(160, 120))
    assert rendered.format == "mp4" and "imageio-ffmpeg" in rendered.encoder
    assert rendered.frames == 10 and rendered.path.stat().st_size > 0
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(rendered.path))
    assert frames == 10


def test_render_video_falls_back_to_gif_without_an_encoder(trace, tmp_path, gl):
    """Runs in a fresh interpreter, so the encoder can be taken away there only."""
    path = save_trace(tmp_path / "t.npz", **_head(trace, 10))
    code = (
        "import brachia_cli.analysis.render as r; r._ffmpeg_writer = lambda: None; "
        f"v = r.render_video({str(path)!r}, {str(tmp_path / 'clip.mp4')!r}, fps=50, "
        "size=(160, 120), isolate=False); print(v.path, v.format, v.encoder)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], check=True, capture_output=True, text=True
    ).stdout.split()
    assert out[-3:] == [str(tmp_path / "clip.gif"), "gif", "Pillow"]
    with Image.open(tmp_path / "clip.gif") as gif:
        assert gif.n_frames == 10 and gif.size == (160, 120)


def test_render_command(trace, tmp_path, gl):
    path = save_trace(tmp_path / "episode_000.npz", **_head(trace, 10))
    result = CliRunner().invoke(
        cli,
        [
            "render",
            str(path),
            "-o",
            str(tmp_path / "snap.png"),
            "--frames",
            "2",
            "--size",
            "160x120",
            "--video",
            str(tmp_path / "clip.gif"),
            "--fps",
            "50",
        ],
    )
    assert result.exit_code == 0, result.output
    assert "MUJOCO_GL=" in result.output and "GIF via Pillow" in result.output
    with Image.open(tmp_path / "snap.png") as image:
        assert image.size == (320, 120)
