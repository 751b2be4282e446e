"""Episode traces: one ``.npz`` per episode, written by ``brachia eval`` and read by the plots
and the renderer.

A trace holds T samples, one per policy step (50 Hz), of env 0..N-1's state after that step.
Arrays (shapes; units; frames as in :mod:`brachia_cli.engines.base`):

=================== =========== ==============================================================
key                 shape       meaning
=================== =========== ==============================================================
t                   (T,)        s since the episode's reset
base_pos            (T, 3)      torso link origin, m, world
base_quat           (T, 4)      torso orientation, w x y z
base_lin_vel        (T, 3)      torso linear velocity, m/s, world
q                   (T, 10)     joint angles, rad, in the robot's joint order
energy              (T,)        torso mechanical energy, J (paper Sec. III-D)
energy_reference    ()          e_ref, J: the stable dual-hand hang (-72 J for MEVITA)
phase               (T,)        reaching hand: 0 left, 1 right
bars_reached        (T,)        bars reached so far in the episode
hook_engaged        (T, 2)      bool, left then right: the hook holds a bar
hook_pos            (T, 2, 3)   hook arc centres, m, world
course_yaml         () text     the course file (``brachia_cli.course.io`` reads it back)
engine              () text     physics engine name (``mujoco``, ``pybullet``, ``hardware``)
label               () text     legend label, e.g. ``flat400 mujoco episode 3``
=================== =========== ==============================================================

Text is stored as 0-d unicode arrays so the file loads with ``allow_pickle=False``;
:func:`load_trace` gives it back as ``str`` (and ``energy_reference`` as ``float``).
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from brachia_cli.course.io import dump_course_text, parse_yaml, validate_course_dict
from brachia_cli.course.model import Course
from brachia_cli.errors import BrachiaError

#: key -> trailing shape after the time axis (None: a scalar, no time axis)
ARRAY_KEYS: dict[str, tuple[int, ...] | None] = {
    "t": (),
    "base_pos": (3,),
    "base_quat": (4,),
    "base_lin_vel": (3,),
    "q": (10,),
    "energy": (),
    "energy_reference": None,
    "phase": (),
    "bars_reached": (),
    "hook_engaged": (2,),
    "hook_pos": (2, 3),
}
TEXT_KEYS = ("course_yaml", "engine", "label")
TRACE_KEYS = (*ARRAY_KEYS, *TEXT_KEYS)


def _check(arrays: dict[str, Any], source: str) -> dict[str, Any]:
    """Every key present with its shape and one common T; returns the normalised arrays."""
    missing = [k for k in TRACE_KEYS if k not in arrays]
    if missing:
        keys = ", ".join(repr(k) for k in missing)
        plural = "s" if len(missing) > 1 else ""
        raise BrachiaError(
            f"{source}: not a brachia trace: missing key{plural} {keys} "
            f"(a trace has: {', '.join(TRACE_KEYS)})"
        )
    out: dict[str, Any] = {}
    length = None
    for key, tail in ARRAY_KEYS.items():
        value = np.asarray(arrays[key])
        if value.dtype.kind not in "biuf":
            raise BrachiaError(f"{source}: key {key!r}: must be numeric, got {value.dtype}")
        if tail is None:
            if value.size != 1:
                raise BrachiaError(f"{source}: key {key!r}: must be one number, got {value.shape}")
            out[key] = float(value.reshape(()))
            continue
        if value.ndim != 1 + len(tail) or value.shape[1:] != tail:
            want = "(T" + "".join(f", {n}" for n in tail) + ")"
            raise BrachiaError(f"{source}: key {key!r}: shape must be {want}, got {value.shape}")
        if length is None:
            length = value.shape[0]
        elif value.shape[0] != length:
            raise BrachiaError(
                f"{source}: key {key!r}: {value.shape[0]} samples, but 't' has {length}"
            )
        out[key] = value.astype(bool) if key == "hook_engaged" else value
    if length == 0:
        raise BrachiaError(f"{source}: the trace has no samples (T = 0)")
    for key in TEXT_KEYS:
        value = np.asarray(arrays[key])
        if value.dtype.kind != "U" or value.size != 1:
            raise BrachiaError(f"{source}: key {key!r}: must be one text string")
        out[key] = str(value.reshape(()))
    return out


def save_trace(path: str | Path, **arrays: Any) -> Path:
    """Write one episode's trace (the keys of :data:`TRACE_KEYS`) as a compressed ``.npz``.

    The arrays are checked first: an incomplete trace never reaches the disk.
    """
    path = Path(path)
    checked = _check(arrays, str(path))
    stored = {k: np.asarray(v) for k, v in checked.items()}
    for key in TEXT_KEYS:
        stored[key] = np.array(checked[key], dtype=str)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, **stored)
    except OSError as exc:
        raise BrachiaError(f"{path}: cannot write trace: {exc.strerror or exc}") from None
    # np.savez adds ".npz" to a name without it
    return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")


def load_trace(path: str | Path) -> dict[str, Any]:
    """Read and check a trace file; text keys come back as ``str``."""
    source = str(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except FileNotFoundError:
        raise BrachiaError(f"{source}: trace file not found") from None
    except IsADirectoryError:
        raise BrachiaError(f"{source}: is a directory, not a trace file (.npz)") from None
    except (ValueError, OSError, zipfile.BadZipFile, EOFError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc).split("\n")[0]
        raise BrachiaError(f"{source}: not a trace file (.npz): {reason}") from None
    return _check(arrays, source)


def trace_course(trace: dict[str, Any], source: str = "trace") -> Course:
    """The course a trace was recorded on, from its ``course_yaml``."""
    text = str(trace["course_yaml"])
    return validate_course_dict(parse_yaml(text, f"{source}: course_yaml"), f"{source}: course")


def base_pitch(base_quat: np.ndarray) -> np.ndarray:
    """(..., 4) w x y z -> (...,) pitch about the world y axis, rad (Z-Y-X Euler angles).

    Positive pitch turns the torso's x axis downward (right-hand rule about +y).
    """
    w, x, y, z = np.moveaxis(np.asarray(base_quat, dtype=np.float64), -1, 0)
    return np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))


def record_trace(
    engine,
    steps: int,
    *,
    env: int = 0,
    targets: np.ndarray | None = None,
    label: str | None = None,
    bar_height: float | None = None,
) -> dict[str, Any]:
    """Step ``engine`` ``steps`` times and return env ``env``'s trace (for tests and scripts).

    ``targets``: joint targets, (steps, 10) or (steps, num_envs, 10); ``None`` holds the
    current targets. Without a task there is no phase or progress: ``phase`` and
    ``bars_reached`` are zero. Energy is relative to ``bar_height`` (default: the height of
    the bar the left hook is on at the first step, else the course's first bar).
    """
    from brachia_cli.engines.base import torso_energy

    course = engine.courses[env]
    rec: dict[str, list] = {
        k: []
        for k in (
            "t",
            "base_pos",
            "base_quat",
            "base_lin_vel",
            "q",
            "energy",
            "hook_engaged",
            "hook_pos",
        )
    }
    for i in range(steps):
        target = None
        if targets is not None:
            target = np.broadcast_to(targets[i], engine.q_target.shape)
        s = engine.step(target)
        if bar_height is None:
            bar = int(s.hook_bar[env, 0])
            bar_height = course.bars[bar if bar >= 0 else 0].center[2]
        rec["t"].append(s.time[env])
        for key in ("base_pos", "base_quat", "base_lin_vel", "q", "hook_engaged", "hook_pos"):
            rec[key].append(getattr(s, key)[env])
        rec["energy"].append(torso_energy(engine.robot, s, bar_height)[env])
    trace = {k: np.asarray(v) for k, v in rec.items()}
    trace["energy_reference"] = np.array(engine.robot.energy_reference)
    trace["phase"] = np.zeros(steps, dtype=np.int64)
    trace["bars_reached"] = np.zeros(steps, dtype=np.int64)
    trace["course_yaml"] = dump_course_text(course)
    trace["engine"] = engine.name
    trace["label"] = label if label is not None else f"{course.name} {engine.name} env {env}"
    return trace


__all__ = ["TRACE_KEYS", "save_trace", "load_trace", "trace_course", "base_pitch", "record_trace"]
