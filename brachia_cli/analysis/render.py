"""Offscreen pictures of an episode trace with MuJoCo's renderer: a snapshot strip (the
paper's ``figure:snap``) and a video.

Each frame puts the trace's state into the MuJoCo model of the robot on the trace's course
(built from the robot's one source by :func:`~brachia_cli.engines.mujoco_engine.build_spec`)
and renders it from the side with a camera that follows the torso. Hooks are drawn green
while they hold a bar, orange otherwise.

GL backend (docs/rendering.md): MuJoCo picks its OpenGL backend once, from the environment
variable ``MUJOCO_GL``, when ``mujoco`` is first imported in a process. Without a display
or GPU, ``egl`` works through Mesa's software rasteriser (llvmpipe); the default (GLFW) needs
an X display. This module therefore sets ``MUJOCO_GL=egl`` unless the user chose a backend,
*before* importing mujoco. If mujoco was imported earlier in the process (e.g. by the
MuJoCo engine) with another backend, the choice can no longer be changed in-process, and
rendering runs in a fresh Python subprocess with the requested backend instead
(``isolate=None`` decides this automatically; see :func:`needs_subprocess`).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported: see the module doc

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from brachia_cli.analysis.trace_io import load_trace, save_trace, trace_course  # noqa: E402
from brachia_cli.errors import BrachiaError  # noqa: E402

Trace = dict[str, Any]

#: side view from the robot's right, travel (+x) to the right. Azimuth 90 looks exactly
#: along the bars and hides the far arm behind the near one; 30 deg more shows both arms.
CAMERA_AZIMUTH = 120.0  # deg
CAMERA_ELEVATION = -12.0  # deg
CAMERA_DISTANCE = 2.4  # m
HOOK_ENGAGED_RGBA = (0.2, 0.75, 0.3, 1.0)
HOOK_FREE_RGBA = (0.85, 0.55, 0.1, 1.0)
SKY_TOP, SKY_HORIZON = (0.93, 0.95, 0.98), (0.62, 0.70, 0.80)  # gradient skybox colours
VIDEO_SUFFIXES = (".mp4", ".mkv", ".mov", ".webm")

_BACKEND_MODULES = ("egl", "osmesa", "glfw", "cgl")


@dataclass(frozen=True)
class Rendered:
    """What a render call wrote."""

    path: Path
    frames: int
    size: tuple[int, int]  # (width, height) of one frame
    format: str  # "png", "mp4", "gif", ...
    encoder: str  # "Pillow", "libx264 (imageio-ffmpeg)", ...
    backend: str  # the MUJOCO_GL backend that rendered
    gl_renderer: str  # the OpenGL renderer string, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
    ms_per_frame: float  # set state + mj_forward + render + read back; mean, 1st excluded
    isolated: bool  # rendered in a subprocess


# --------------------------------------------------------------------------- GL backend


def gl_backend() -> str:
    """The OpenGL backend mujoco uses in this process (``egl``, ``osmesa``, ``glfw``...).

    Fixed when mujoco was first imported; ``none`` if rendering is disabled or its
    backend failed to import.
    """
    module = getattr(getattr(mujoco, "GLContext", None), "__module__", "") or ""
    name = module.rsplit(".", 1)[-1]
    return name if module.startswith("mujoco.") and name in _BACKEND_MODULES else "none"


def requested_backend() -> str:
    """The backend ``MUJOCO_GL`` asks for now (mujoco's default on this OS if unset)."""
    value = os.environ.get("MUJOCO_GL", "").lower().strip()
    if value in ("", "enable", "enabled", "on", "true", "1"):
        return "cgl" if sys.platform == "darwin" else "glfw"
    if value in ("disable", "disabled", "off", "false", "0"):
        return "none"
    return value


def needs_subprocess() -> bool:
    """True when mujoco was imported with another backend than ``MUJOCO_GL`` asks for."""
    return gl_backend() != requested_backend()


# --------------------------------------------------------------------------- one scene


class TraceScene:
    """The robot on the trace's course, posed at any sample of the trace and rendered."""

    def __init__(self, trace: Trace, size: tuple[int, int] = (320, 240), shadows: bool = False):
        """``shadows``: off by default: in software GL (llvmpipe) the 4096-pixel shadow map
        costs about 4x the rest of a frame (docs/rendering.md)."""
        from brachia_cli.engines.base import EngineConfig
        from brachia_cli.engines.mujoco_engine import build_spec
        from brachia_cli.robot.model import load_robot

        width, height = (int(s) for s in size)
        self.trace = trace
        robot = load_robot()
        spec = build_spec(robot, trace_course(trace, trace.get("label") or "trace"), EngineConfig())
        spec.visual.global_.offwidth = max(width, spec.visual.global_.offwidth)
        spec.visual.global_.offheight = max(height, spec.visual.global_.offheight)
        # picture only (the physics model is untouched): a sky instead of black
        spec.add_texture(
            name="render_sky",
            type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
            rgb1=list(SKY_TOP),
            rgb2=list(SKY_HORIZON),
            width=64,
            height=64,
        )
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        m.vis.headlight.ambient[:] = 0.35
        m.vis.headlight.diffuse[:] = 0.55
        nid = mujoco.mj_name2id
        self._qadr = np.array(
            [m.jnt_qposadr[nid(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in robot.joint_names]
        )
        self._hook_geoms = [
            np.array([nid(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in h.collisions])
            for h in robot.hooks
        ]  # left, right
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.azimuth = CAMERA_AZIMUTH
        self.camera.elevation = CAMERA_ELEVATION
        self.camera.distance = CAMERA_DISTANCE
        backend = gl_backend()
        try:
            self.renderer = mujoco.Renderer(m, height=height, width=width)
        except Exception as exc:  # mujoco.FatalError, ImportError from the GL backend...
            raise BrachiaError(
                f"offscreen rendering unavailable (MUJOCO_GL={backend}): "
                f"{' '.join(str(exc).split())}; without a display use MUJOCO_GL=egl "
                "(needs libegl1 and Mesa's libgl1-mesa-dri) or MUJOCO_GL=osmesa"
            ) from None
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = shadows
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        self.backend = backend
        self.gl_renderer = _gl_renderer_name(self.renderer)
        self.size = (width, height)
        self.render_seconds = 0.0
        self.first_frame_seconds = 0.0
        self.frames_rendered = 0

    def close(self) -> None:
        self.renderer.close()

    def __enter__(self) -> TraceScene:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def frame(self, i: int) -> np.ndarray:
        """(height, width, 3) uint8 picture of sample ``i``."""
        start = time.perf_counter()
        tr, m, d = self.trace, self.model, self.data
        d.qpos[0:3] = tr["base_pos"][i]
        quat = np.asarray(tr["base_quat"][i], dtype=np.float64)
        d.qpos[3:7] = quat / np.linalg.norm(quat)
        d.qpos[self._qadr] = tr["q"][i]
        d.qvel[:] = 0.0
        for geoms, engaged in zip(self._hook_geoms, tr["hook_engaged"][i], strict=True):
            m.geom_rgba[geoms] = HOOK_ENGAGED_RGBA if engaged else HOOK_FREE_RGBA
        mujoco.mj_forward(m, d)
        torso = np.asarray(tr["base_pos"][i], dtype=np.float64)
        hooks_z = float(np.mean(np.asarray(tr["hook_pos"][i])[:, 2]))
        # follow the torso; aim between it and the hooks so arms and bars stay in view
        self.camera.lookat[:] = (torso[0], torso[1], 0.5 * (torso[2] + hooks_z))
        self.renderer.update_scene(d, camera=self.camera)
        pixels = self.renderer.render().copy()
        elapsed = time.perf_counter() - start
        if self.frames_rendered == 0:
            self.first_frame_seconds = elapsed  # GL warm-up (shaders, buffers)
        else:
            self.render_seconds += elapsed
        self.frames_rendered += 1
        return pixels

    @property
    def ms_per_frame(self) -> float:
        """Mean time of one frame after the first (the first if only one was rendered)."""
        if self.frames_rendered <= 1:
            return 1000.0 * self.first_frame_seconds
        return 1000.0 * self.render_seconds / (self.frames_rendered - 1)


def _gl_renderer_name(renderer) -> str:
    """The OpenGL renderer string (e.g. llvmpipe), or "" if it cannot be asked."""
    try:
        from OpenGL import GL

        context = getattr(renderer, "_gl_context", None)
        if context is not None:
            context.make_current()
        name = GL.glGetString(GL.GL_RENDERER)
        return name.decode() if isinstance(name, bytes) else str(name or "")
    except Exception:  # informational only
        return ""


# --------------------------------------------------------------------------- strip and video


def _sample_indices(trace: Trace, frames: int) -> np.ndarray:
    n = len(trace["t"])
    return np.unique(np.linspace(0, n - 1, max(1, min(frames, n))).round().astype(int))


def _video_indices(trace: Trace, fps: float) -> np.ndarray:
    """Trace samples nearest to real-time frame times ``t0, t0 + 1/fps, ...``."""
    t = np.asarray(trace["t"], dtype=np.float64)
    count = int(np.floor((t[-1] - t[0]) * fps + 1e-6)) + 1
    times = t[0] + np.arange(count) / fps
    right = (
        np.clip(np.searchsorted(t, times), 1, len(t) - 1)
        if len(t) > 1
        else np.zeros(count, dtype=int)
    )
    if len(t) == 1:
        return right
    left = right - 1
    return np.where(np.abs(t[left] - times) <= np.abs(t[right] - times), left, right)


def _label(image, text: str) -> None:
    """Time label in the top-left corner of a PIL image, on a dark box."""
    from PIL import ImageDraw, ImageFont

    draw = ImageDraw.Draw(image)
    font_size = max(10, image.height // 16)
    try:
        font = ImageFont.load_default(size=font_size)
    except TypeError:  # Pillow < 10.1: a fixed bitmap font
        font = ImageFont.load_default()
    left, top, right, bottom = draw.textbbox((6, 4), text, font=font)
    draw.rectangle((left - 3, top - 2, right + 3, bottom + 2), fill=(30, 30, 30))
    draw.text((6, 4), text, fill=(255, 255, 255), font=font)


def _write_strip(trace: Trace, out: Path, frames: int, size: tuple[int, int]) -> Rendered:
    from PIL import Image

    indices = _sample_indices(trace, frames)
    with TraceScene(trace, size) as scene:
        pictures = []
        for i in indices:
            image = Image.fromarray(scene.frame(int(i)))
            _label(image, f"t = {float(trace['t'][i]):.2f} s")
            pictures.append(np.asarray(image))
        width, height = scene.size
        strip = np.concatenate(pictures, axis=1)
        strip[:, [k * width for k in range(1, len(pictures))]] = 255  # thin separators
        _ensure_parent(out)
        try:
            Image.fromarray(strip).save(out, format="PNG")
        except OSError as exc:
            raise BrachiaError(f"{out}: cannot write: {exc.strerror or exc}") from None
        return Rendered(
            out,
            len(pictures),
            (width, height),
            "png",
            "Pillow",
            scene.backend,
            scene.gl_renderer,
            scene.ms_per_frame,
            False,
        )


def _ffmpeg_writer():
    """imageio-ffmpeg's frame writer, or None if it is not installed."""
    try:
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
    except Exception:  # not installed, or its bundled ffmpeg is missing
        return None
    return imageio_ffmpeg.write_frames


def _write_video(trace: Trace, out: Path, fps: float, size: tuple[int, int]) -> Rendered:
    indices = _video_indices(trace, fps)
    write_frames = _ffmpeg_writer() if out.suffix.lower() in VIDEO_SUFFIXES else None
    if out.suffix.lower() != ".gif" and write_frames is None:
        out = out.with_suffix(".gif")  # no encoder for the asked container: say so below
    _ensure_parent(out)
    with TraceScene(trace, size) as scene:
        width, height = scene.size
        if write_frames is not None:
            codec = "libvpx-vp9" if out.suffix.lower() == ".webm" else "libx264"
            writer = write_frames(
                str(out),
                (width, height),
                fps=fps,
                codec=codec,
                pix_fmt_out="yuv420p",
                macro_block_size=2,
                ffmpeg_log_level="error",
            )
            try:
                writer.send(None)  # start ffmpeg
                for i in indices:
                    writer.send(np.ascontiguousarray(scene.frame(int(i))))
            except (OSError, RuntimeError) as exc:
                raise BrachiaError(f"{out}: video encoding failed: {exc}") from None
            finally:
                writer.close()
            fmt, encoder = out.suffix.lower().lstrip("."), f"{codec} (imageio-ffmpeg)"
        else:
            from PIL import Image

            images = [Image.fromarray(scene.frame(int(i))) for i in indices]
            try:
                images[0].save(
                    out,
                    format="GIF",
                    save_all=True,
                    append_images=images[1:],
                    duration=max(20, round(1000 / fps)),
                    loop=0,
                )
            except OSError as exc:
                raise BrachiaError(f"{out}: cannot write: {exc.strerror or exc}") from None
            fmt, encoder = "gif", "Pillow"
        return Rendered(
            out,
            len(indices),
            (width, height),
            fmt,
            encoder,
            scene.backend,
            scene.gl_renderer,
            scene.ms_per_frame,
            False,
        )


def _ensure_parent(out: Path) -> None:
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BrachiaError(f"{out.parent}: cannot create folder: {exc.strerror or exc}") from None


# --------------------------------------------------------------------------- public API


def _check_size(size) -> tuple[int, int]:
    width, height = (int(s) for s in size)
    if not (16 <= width <= 4096 and 16 <= height <= 4096):
        raise BrachiaError(f"frame size must be 16..4096 pixels each way, got {width}x{height}")
    return width, height


def render_strip(
    trace: Trace | str | Path,
    out_png: str | Path,
    frames: int = 6,
    size: tuple[int, int] = (320, 240),
    isolate: bool | None = None,
) -> Rendered:
    """A snapshot strip: ``frames`` pictures evenly spaced over the trace, side by side,
    each labelled with its time. The PNG is ``frames * width`` by ``height`` pixels.

    ``isolate``: render in a subprocess (``None``: only when :func:`needs_subprocess`).
    """
    if frames < 1:
        raise BrachiaError(f"frames must be at least 1, got {frames}")
    options = {"frames": int(frames), "size": _check_size(size)}
    return _dispatch("strip", trace, Path(out_png), options, isolate)


def render_video(
    trace: Trace | str | Path,
    out_path: str | Path,
    fps: float = 25,
    size: tuple[int, int] = (320, 240),
    isolate: bool | None = None,
) -> Rendered:
    """A real-time video of the trace at ``fps`` frames per second.

    ``.mp4`` (H.264; also ``.mkv``, ``.mov``, ``.webm``) through the ffmpeg bundled with
    ``imageio-ffmpeg``; ``.gif`` through Pillow. Without imageio-ffmpeg a video path gets a
    ``.gif`` suffix instead: the returned :class:`Rendered` says what was written.
    """
    if not 0 < fps <= 240:
        raise BrachiaError(f"fps must be in (0, 240], got {fps}")
    options = {"fps": float(fps), "size": _check_size(size)}
    return _dispatch("video", trace, Path(out_path), options, isolate)


def _dispatch(kind: str, trace, out: Path, options: dict, isolate: bool | None) -> Rendered:
    if isolate is None:
        isolate = needs_subprocess()
    if isolate:
        return _render_in_subprocess(kind, trace, out, options)
    trace = trace if isinstance(trace, dict) else load_trace(trace)
    if kind == "strip":
        return _write_strip(trace, out, options["frames"], options["size"])
    return _write_video(trace, out, options["fps"], options["size"])


def _subprocess_env() -> dict[str, str]:
    env = dict(os.environ)
    backend = os.environ.get("MUJOCO_GL") or "egl"
    env["MUJOCO_GL"] = backend
    if backend in ("egl", "osmesa") and env.get("PYOPENGL_PLATFORM", backend) != backend:
        env["PYOPENGL_PLATFORM"] = backend  # PyOpenGL must use the same platform
    return env


def _run_worker(request: dict) -> dict:
    """Run :func:`_worker_main` in a fresh interpreter; its JSON answer or a BrachiaError."""
    code = ("import sys; from brachia_cli.analysis.render import _worker_main; "
            "sys.exit(_worker_main())")
    try:
        proc = subprocess.run(
            [sys.executable, "-c", code, json.dumps(request)],
            capture_output=True,
            text=True,
            env=_subprocess_env(),
            timeout=request.get("timeout", 1800),
        )
    except subprocess.TimeoutExpired:
        raise BrachiaError("rendering subprocess timed out") from None
    lines = proc.stdout.strip().splitlines()
    if proc.returncode == 0 and lines:
        return json.loads(lines[-1])
    message = proc.stderr.strip().splitlines()
    if proc.returncode == 2 and message:  # a BrachiaError in the worker: its one line
        raise BrachiaError(message[-1])
    tail = " | ".join(message[-3:]) or f"exit code {proc.returncode}"
    raise BrachiaError(
        f"rendering subprocess failed (MUJOCO_GL={_subprocess_env()['MUJOCO_GL']}): {tail}"
    )


def _render_in_subprocess(kind: str, trace, out: Path, options: dict) -> Rendered:
    with tempfile.TemporaryDirectory(prefix="brachia-render-") as tmp:
        if isinstance(trace, dict):
            trace = save_trace(Path(tmp) / "trace.npz", **trace)
        request = {"kind": kind, "trace": str(trace), "out": str(out), **options}
        answer = _run_worker(request)
    answer["path"] = Path(answer["path"])
    answer["size"] = tuple(answer["size"])
    answer["isolated"] = True
    return Rendered(**answer)


def _worker_main(argv: list[str] | None = None) -> int:
    """Subprocess side: ``{"kind": "strip"|"video"|"probe", ...}`` -> one JSON line."""
    request = json.loads((sys.argv[1:] if argv is None else argv)[0])
    try:
        if request["kind"] == "probe":
            print(json.dumps({"reason": _probe_here(tuple(request["size"]))}))
            return 0
        options = {k: request[k] for k in ("frames", "fps") if k in request}
        rendered = _dispatch(
            request["kind"],
            request["trace"],
            Path(request["out"]),
            {**options, "size": tuple(request["size"])},
            isolate=False,
        )
    except BrachiaError as exc:
        print(str(exc).replace("\n", " "), file=sys.stderr)
        return 2
    answer = asdict(rendered)
    answer["path"] = str(rendered.path)
    print(json.dumps(answer))
    return 0


def _probe_here(size: tuple[int, int]) -> str | None:
    try:
        renderer = mujoco.Renderer(_probe_model(), height=size[1], width=size[0])
    except Exception as exc:
        return f"MUJOCO_GL={gl_backend()}: {' '.join(str(exc).split())}"
    renderer.close()
    return None


def _probe_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><geom type='sphere' size='0.1'/></worldbody></mujoco>"
    )


@lru_cache(maxsize=4)
def renderer_unavailable(size: tuple[int, int] = (320, 240)) -> str | None:
    """Why rendering cannot work here (a one-line reason), or None when it can.

    Tries to create a renderer the way :func:`render_strip` would (in a subprocess where
    :func:`needs_subprocess`), so tests can skip with the reason.
    """
    if not needs_subprocess():
        return _probe_here(size)
    try:
        return _run_worker({"kind": "probe", "size": list(size), "timeout": 120})["reason"]
    except BrachiaError as exc:
        return str(exc)


__all__ = [
    "Rendered",
    "TraceScene",
    "render_strip",
    "render_video",
    "gl_backend",
    "requested_backend",
    "needs_subprocess",
    "renderer_unavailable",
]
