"""An engine whose envs are stepped by worker processes (``EngineConfig.workers > 1``).

PyBullet has no threads of its own and one client per env, so the only way to use more
than one core is more processes. :class:`WorkerEngine` splits the ``num_envs`` envs into
W contiguous slices; worker ``w`` holds an ordinary in-process engine (the named class,
``workers=1``) for its slice. It exposes the :class:`Engine` interface unchanged.

Per policy step nothing is pickled: the targets and gains live in shared memory that the
workers' engines use *as* their ``q_target``, ``kp`` and ``kd``; each worker writes every
field of its :class:`EngineState` into shared arrays after every command; the parent
sends a one-byte "step" to each worker and waits for a one-byte answer. The rare
operations (reset, courses, friction, contact softness, gains, inertials, fixture, close)
go through the same pipe, pickled.

Start method: ``spawn``. The training process has imported torch (OpenMP and intra-op
thread pools, possibly a CUDA context); a ``fork`` copies a process whose other threads
may hold locks the child then waits on forever, and it copies every open descriptor, so
one worker would hold the parent's end of another worker's pipe and would not see the
parent die. A spawned worker is a fresh interpreter that receives only its own pipe end
and the shared arrays; it costs about a second of imports once per engine.

Workers die with the parent: each waits on its pipe and exits on end-of-file (the parent
is gone); on Linux, a worker started from the main thread also asks the kernel for
SIGKILL when its parent dies (``PR_SET_PDEATHSIG``), which covers a parent killed while
the worker is busy. They are daemonic (terminated at the parent's exit) and ``close()``
joins them.
"""

from __future__ import annotations

import ctypes
import multiprocessing as mp
import os
import pickle
import signal
import sys
import threading
import traceback
import weakref
from dataclasses import fields, replace
from multiprocessing.connection import wait

import numpy as np

from brachia_cli.course.model import Course
from brachia_cli.engines.base import Engine, EngineConfig, EngineState
from brachia_cli.errors import BrachiaError
from brachia_cli.robot.model import RobotModel
from brachia_cli.timing import OFF

_STEP, _CALL, _CLOSE = b"S", b"C", b"X"  # parent -> worker
_OK, _RESULT, _ERROR = b"", b"R", b"E"  # worker -> parent
_JOIN_TIMEOUT_S = 10.0

_TYPECODE = {np.float64: "d", np.bool_: "B", np.int64: "q"}


def _state_layout(num_joints: int) -> dict[str, tuple[tuple[int, ...], type]]:
    """Per-env shape and dtype of every :class:`EngineState` field (docs in base.py)."""
    vec3, both = (3,), (2,)
    layout = {
        "time": ((), np.float64),
        "base_pos": (vec3, np.float64),
        "base_quat": ((4,), np.float64),
        "base_lin_vel": (vec3, np.float64),
        "base_ang_vel": (vec3, np.float64),
        "q": ((num_joints,), np.float64),
        "qd": ((num_joints,), np.float64),
        "tau": ((num_joints,), np.float64),
        "qd_peak": ((num_joints,), np.float64),
        "hook_pos": ((2, 3), np.float64),
        "hook_quat": ((2, 4), np.float64),
        "hook_vel": ((2, 3), np.float64),
        "hook_touch": (both, np.bool_),
        "hook_engaged": (both, np.bool_),
        "hook_bar": (both, np.int64),
        "hook_force": ((2, 3), np.float64),
        "forearm_touch": (both, np.bool_),
    }
    missing = {f.name for f in fields(EngineState)} - layout.keys()
    if missing:  # a new state field must be carried across processes too
        raise BrachiaError(f"workers.py has no shared array for EngineState field(s) "
                           f"{sorted(missing)}")
    return layout


def _command_layout(num_joints: int) -> dict[str, tuple[tuple[int, ...], type]]:
    layout = {name: ((num_joints,), np.float64) for name in ("q_target", "kp", "kd")}
    layout.update({name: ((), np.float64) for name in ("supply_scale", "command_delay")})
    return layout


def _allocate(layout, n: int) -> dict[str, mp.sharedctypes.RawArray]:
    return {name: mp.RawArray(_TYPECODE[dtype], n * int(np.prod(shape, dtype=int)))
            for name, (shape, dtype) in layout.items()}


def _views(raw, layout, n: int) -> dict[str, np.ndarray]:
    """numpy views (n, ...) of the shared arrays."""
    return {name: np.frombuffer(raw[name], dtype=dtype).reshape((n, *shape))
            for name, (shape, dtype) in layout.items()}


def _die_with_parent(parent_pid: int) -> None:
    """Ask Linux to SIGKILL this worker when its parent dies; leave at once if it has."""
    if sys.platform.startswith("linux"):
        pr_set_pdeathsig = 1
        ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, int(signal.SIGKILL))
    if os.getppid() != parent_pid:
        os._exit(1)


def _worker_main(engine_cls, robot, courses, config, lo, hi, raw_state, raw_command,
                 conn, parent_pid, pdeathsig) -> None:
    """One worker: an in-process engine for envs ``lo:hi``, driven through ``conn``."""
    if pdeathsig:
        _die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    n_all = len(np.frombuffer(raw_state["time"], dtype=np.float64))
    nj = len(robot.joints)
    state = {k: v[lo:hi] for k, v in _views(raw_state, _state_layout(nj), n_all).items()}
    command = {k: v[lo:hi]
               for k, v in _views(raw_command, _command_layout(nj), n_all).items()}

    def publish(engine) -> None:
        s = engine.state
        for name, view in state.items():
            view[:] = getattr(s, name)

    def failure(what: str, exc: BaseException) -> bytes:
        where = traceback.extract_tb(exc.__traceback__)[-1]
        return _ERROR + (f"{what}: {type(exc).__name__}: {exc} "
                         f"({os.path.basename(where.filename)}:{where.lineno})").encode()

    try:
        engine = engine_cls(robot, courses, num_envs=hi - lo, config=config)
        for name, view in command.items():
            view[:] = getattr(engine, name)
            setattr(engine, name, view)  # the engine steps on the shared targets and gains
        publish(engine)
        reply = _OK
    except Exception as exc:  # noqa: BLE001 - any failure goes back to the parent
        engine, reply = None, failure("building the engine", exc)
    try:
        conn.send_bytes(reply)
        while engine is not None:
            try:
                msg = conn.recv_bytes()
            except EOFError:  # the parent is gone
                break
            op = msg[:1]
            what = "step" if op == _STEP else "close" if op == _CLOSE else repr(op)
            try:
                if op == _STEP:
                    engine.step()
                    publish(engine)
                    reply = _OK
                elif op == _CALL:
                    method, args, kwargs = pickle.loads(msg[1:])
                    what = method
                    result = getattr(engine, method)(*args, **kwargs)
                    publish(engine)
                    reply = _RESULT + pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL)
                elif op == _CLOSE:
                    engine.close()
                    engine = None
                    conn.send_bytes(_OK)
                    break
                else:
                    reply = _ERROR + f"unknown command {op!r}".encode()
            except Exception as exc:  # noqa: BLE001
                reply = failure(what, exc)
            conn.send_bytes(reply)
    except (BrokenPipeError, ConnectionResetError):  # the parent is gone
        pass
    finally:
        if engine is not None:
            engine.close()


def _shutdown(procs, conns) -> None:
    """Ask every worker to close, join them, and kill any that do not leave."""
    for conn in conns:
        try:
            conn.send_bytes(_CLOSE)
        except (OSError, ValueError):
            pass
    for proc in procs:
        proc.join(_JOIN_TIMEOUT_S)
        if proc.is_alive():
            proc.kill()
            proc.join()
    for conn in conns:
        conn.close()


class WorkerEngine(Engine):
    """The envs of ``engine_cls`` split over ``config.workers`` processes."""

    def __init__(self, engine_cls: type[Engine] | None, robot: RobotModel,
                 courses: Course | list[Course], num_envs: int = 1,
                 config: EngineConfig | None = None, mix: str | None = None):
        """``engine_cls``'s envs over ``config.workers`` processes; or, with ``mix`` (an
        engine mix, :mod:`brachia_cli.engines.mixed`; ``engine_cls`` None), one worker per
        engine of the mix, each with its share of the envs."""
        from brachia_cli.engines.mixed import engine_classes, mix_counts, parse_mix

        self._engine_cls = engine_cls
        self._mix = None
        if mix is not None:
            parts = parse_mix(mix)
            self._mix = list(zip(engine_classes(parts), mix_counts(parts, num_envs),
                                 strict=True))
            self.name = mix
            # per engine; the mix has neither as a whole (physics_checks reads them)
            self.implicit_motor_slope = self.caps_at_no_load_speed = False
        else:
            self.name = engine_cls.name
            self.implicit_motor_slope = engine_cls.implicit_motor_slope
            self.caps_at_no_load_speed = engine_cls.caps_at_no_load_speed
        self._raw_command = None
        self._commands: dict[str, np.ndarray] = {}
        self._procs: list = []
        self._conns: list = []
        super().__init__(robot, courses, num_envs=num_envs, config=config)

    # the targets, gains, supply scales and command delays are the shared arrays;
    # assigning one copies into it, so that code that rebinds them (the base class does)
    # still reaches the workers
    def _command(name):  # noqa: N805 - a property factory, evaluated in the class body
        def get(self):
            return self._commands.get(name, self.__dict__.get(f"_{name}_local"))

        def set_(self, value):
            if name in self._commands:
                self._commands[name][:] = value
            else:
                self.__dict__[f"_{name}_local"] = value

        return property(get, set_)

    q_target = _command("q_target")
    kp = _command("kp")
    kd = _command("kd")
    supply_scale = _command("supply_scale")
    command_delay = _command("command_delay")
    del _command

    def _build(self) -> None:
        n, nj = self.num_envs, len(self.robot.joints)
        if self._mix is not None:  # one worker per engine of the mix, in its order
            bounds = np.concatenate([[0], np.cumsum([count for _, count in self._mix])])
            classes = [cls for cls, _ in self._mix]
        else:
            workers = int(self.config.workers)
            if workers < 1:
                raise BrachiaError(f"EngineConfig.workers must be at least 1, got {workers}")
            workers = min(workers, n)
            bounds = np.linspace(0, n, workers + 1).round().astype(int)
            classes = [self._engine_cls] * workers
        self._slices = [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
        self._classes = classes
        self._raw_state = _allocate(_state_layout(nj), n)
        self._raw_command = _allocate(_command_layout(nj), n)
        self._shared = _views(self._raw_state, _state_layout(nj), n)
        commands = _views(self._raw_command, _command_layout(nj), n)
        for name, view in commands.items():
            view[:] = getattr(self, name)
        self._commands = commands
        ctx = mp.get_context("spawn")
        inner = replace(self.config, workers=1)
        pdeathsig = threading.current_thread() is threading.main_thread()
        for w, (lo, hi) in enumerate(self._slices):
            parent_end, child_end = ctx.Pipe(duplex=True)
            proc = ctx.Process(
                target=_worker_main, name=f"brachia-{classes[w].name}-worker-{w}",
                daemon=True,
                args=(classes[w], self.robot, self.courses[lo:hi], inner, lo, hi,
                      self._raw_state, self._raw_command, child_end, os.getpid(), pdeathsig))
            proc.start()
            child_end.close()
            self._procs.append(proc)
            self._conns.append(parent_end)
        self._finalizer = weakref.finalize(self, _shutdown, self._procs, self._conns)
        try:
            self._gather("building the engine")
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ transport
    def _describe(self, w: int) -> str:
        lo, hi = self._slices[w]
        return (f"{self._classes[w].name} worker {w} (envs {lo}-{hi - 1}, "
                f"pid {self._procs[w].pid})")

    def engine_of(self, env: int) -> str:
        """The name of the engine that steps env ``env``."""
        for (lo, hi), cls in zip(self._slices, self._classes, strict=True):
            if lo <= env < hi:
                return cls.name
        raise BrachiaError(f"env {env} outside 0-{self.num_envs - 1}")

    def _receive(self, w: int, what: str) -> bytes:
        conn, proc = self._conns[w], self._procs[w]
        while True:
            ready = wait([conn, proc.sentinel])
            if conn in ready:
                try:
                    return conn.recv_bytes()
                except (EOFError, OSError):
                    pass
            proc.join(1.0)
            raise BrachiaError(f"{self._describe(w)} died (exit code {proc.exitcode}) "
                               f"during {what}")

    def _gather(self, what: str, workers=None) -> list:
        """Wait for every worker's answer (all of them, so the pipes stay in step), then
        raise the first failure as a :class:`BrachiaError` naming the worker."""
        workers = range(len(self._conns)) if workers is None else workers
        results, errors = {}, []
        for w in workers:
            try:
                reply = self._receive(w, what)
            except BrachiaError as exc:
                errors.append(str(exc))
                continue
            if reply[:1] == _ERROR:
                errors.append(f"{self._describe(w)} failed in {reply[1:].decode()}")
            elif reply[:1] == _RESULT:
                results[w] = pickle.loads(reply[1:])
            else:
                results[w] = None
        if errors:
            raise BrachiaError("; ".join(errors))
        return [results[w] for w in workers]

    def _send(self, w: int, payload: bytes, what: str) -> None:
        if not self._conns:
            raise BrachiaError(f"{what} on a closed {self.name} engine")
        try:
            self._conns[w].send_bytes(payload)
        except (BrokenPipeError, ConnectionResetError, OSError) as exc:
            raise BrachiaError(f"{self._describe(w)} cannot be reached during {what}: "
                               f"{exc}") from exc

    def _call(self, method: str, per_worker: dict[int, tuple[tuple, dict]]) -> dict:
        """Run ``method(*args, **kwargs)`` on the given workers' engines, all at once."""
        for w, (args, kwargs) in per_worker.items():
            self._send(w, _CALL + pickle.dumps((method, args, kwargs),
                                               protocol=pickle.HIGHEST_PROTOCOL), method)
        self._state = None
        return dict(zip(per_worker, self._gather(method, list(per_worker)), strict=True))

    def _split(self, env_ids):
        """Global env ids -> {worker: (rows of env_ids, local ids)}."""
        env_ids = np.atleast_1d(np.asarray(env_ids, dtype=int))
        if np.any((env_ids < 0) | (env_ids >= self.num_envs)):
            raise BrachiaError(f"env ids {env_ids.tolist()} outside 0-{self.num_envs - 1}")
        out = {}
        for w, (lo, hi) in enumerate(self._slices):
            rows = np.flatnonzero((env_ids >= lo) & (env_ids < hi))
            if len(rows):
                out[w] = (rows, env_ids[rows] - lo)
        return out

    def _scatter(self, method: str, env_ids, *arrays, **options) -> None:
        """Call ``method(local_ids, *rows of arrays, **options)`` on the owning workers;
        ``None`` arrays stay ``None``."""
        calls = {}
        for w, (rows, local) in self._split(env_ids).items():
            args = tuple(None if a is None else a[rows] for a in arrays)
            calls[w] = ((local, *args), options)
        self._call(method, calls)

    def _gather_envs(self, method: str):
        """Concatenate a per-env answer (arrays or tuples/dicts of arrays) over workers."""
        parts = self._call(method, {w: ((), {}) for w in range(len(self._slices))})
        parts = [parts[w] for w in range(len(self._slices))]
        first = parts[0]
        if isinstance(first, dict):
            return {k: np.concatenate([p[k] for p in parts]) for k in first}
        if isinstance(first, tuple):
            return tuple(np.concatenate(col) for col in zip(*parts, strict=True))
        return np.concatenate(parts)

    # ------------------------------------------------------------------ interface
    def step(self, q_target: np.ndarray | None = None) -> EngineState:
        if not self._conns:
            raise BrachiaError(f"step on a closed {self.name} engine")
        if q_target is not None:
            self._commands["q_target"][:] = q_target
        # the workers run the PD, the physics and their own read-back: one section here
        with getattr(self, "timer", OFF).section("physics"):
            for w in range(len(self._conns)):
                self._send(w, _STEP, "step")
            self._gather("step")
        self._state = None
        return self.state

    def _compute_state(self) -> EngineState:
        # a copy: a state returned earlier must not change under the caller's feet
        return EngineState(**{name: view.copy() for name, view in self._shared.items()})

    def reset(self, env_ids, base_pos, base_quat, q, qd=None, base_lin_vel=None,
              base_ang_vel=None) -> None:
        env_ids = np.atleast_1d(np.asarray(env_ids, dtype=int))
        k, nj = len(env_ids), len(self.robot.joints)

        def rows(a, width):
            return None if a is None else np.asarray(a, dtype=np.float64).reshape(k, width)

        self._scatter("reset", env_ids, rows(base_pos, 3), rows(base_quat, 4), rows(q, nj),
                      rows(qd, nj), rows(base_lin_vel, 3), rows(base_ang_vel, 3))

    def set_friction(self, env_ids, friction) -> None:
        env_ids = np.atleast_1d(np.asarray(env_ids, dtype=int))
        friction = np.broadcast_to(np.asarray(friction, dtype=np.float64), env_ids.shape)
        self._scatter("set_friction", env_ids, friction)

    def set_gains(self, env_ids, kp, kd) -> None:
        """The gains are shared arrays, and each worker's engine also takes them through
        its own ``set_gains``: an adapter that keeps gains in its model as well (MuJoCo's
        PD actuators) must write them there."""
        super().set_gains(env_ids, kp, kd)
        env_ids = np.atleast_1d(np.asarray(env_ids, dtype=int))
        self._scatter("set_gains", env_ids, self.kp[env_ids].copy(), self.kd[env_ids].copy())

    def _write_contact_softness(self, env_ids, scale) -> None:
        self._scatter("set_contact_softness", env_ids, scale)

    def set_link_masses(self, env_ids, masses) -> None:
        self.set_link_inertials(env_ids, masses=masses)

    def set_link_coms(self, env_ids, coms) -> None:
        self.set_link_inertials(env_ids, coms=coms)

    def set_link_inertials(self, env_ids, masses=None, coms=None) -> None:
        env_ids = np.atleast_1d(np.asarray(env_ids, dtype=int))
        k, nl = len(env_ids), len(self.robot.links)
        masses = None if masses is None else np.asarray(masses, dtype=np.float64).reshape(k, nl)
        coms = None if coms is None else np.asarray(coms, dtype=np.float64).reshape(k, nl, 3)
        calls = {}
        for w, (rows, local) in self._split(env_ids).items():
            calls[w] = ((local,), {"masses": None if masses is None else masses[rows],
                                   "coms": None if coms is None else coms[rows]})
        self._call("set_link_inertials", calls)

    def set_fixture(self, env_ids, enabled: bool) -> None:
        self._scatter("set_fixture", env_ids, enabled=bool(enabled))

    def _write_courses(self, env_ids, courses) -> None:
        """Each worker's engine takes its envs' courses (pickled, like a reset); the
        parent's tables follow in :meth:`Engine.set_courses`."""
        calls = {}
        for w, (rows, local) in self._split(env_ids).items():
            calls[w] = ((local, [courses[r] for r in rows]), {})
        self._call("set_courses", calls)

    def close(self) -> None:
        if self._conns:
            self._finalizer()  # runs _shutdown once
            self._conns.clear()
            self._procs.clear()

    # ------------------------------------------------- adapter hooks (not the hot path)
    def _read_joints(self):
        return self._gather_envs("_read_joints")

    def _read_bodies(self):
        return self._gather_envs("_read_bodies")

    def _read_contacts(self):
        parts = self._call("_read_contacts", {w: ((), {}) for w in range(len(self._slices))})
        contacts = []
        for w, (lo, _) in enumerate(self._slices):
            for c in parts[w]:
                c.env += lo
                contacts.append(c)
        return contacts

    def _write_state(self, env_ids, base_pos, base_quat, base_lin_vel, base_ang_vel, q, qd):
        self._scatter("_write_state", env_ids, base_pos, base_quat, base_lin_vel,
                      base_ang_vel, q, qd)

    def _write_torques(self, tau) -> None:
        raise BrachiaError("torques cannot be written physics step by physics step across "
                           "worker processes; use EngineConfig(workers=1) (the HIL does)")

    def _step_physics(self) -> None:
        raise BrachiaError("single physics steps are not available across worker "
                           "processes; use EngineConfig(workers=1) (the HIL does)")


__all__ = ["WorkerEngine"]
