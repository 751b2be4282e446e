"""PyBullet adapter: up to 32 envs share one DIRECT physics client
(``EngineConfig.pybullet_envs_per_client``); a client costs ~28 MiB before anything is
loaded into it, an env's robot and bars ~0.3 MiB.

Envs sharing a client are not moved apart: each lies at its own course coordinates, on
top of the others, and a collision filter group per env (one bit of Bullet's 32-bit
group/mask; the floor slab, shared, collides with every group) keeps its robot touching
only its own bars and the floor, so positions need no offset (an offset of 100 m would
also round every position 2^7 times more coarsely). Each env is its own simulation
island, solved on its own, yet the trajectories are not bit-identical to one client per
env: the first policy step differs by ~4e-11 m (2e-6 m for a sliding hook), which the
hanging robot amplifies (2e-4 m after 40 held steps); most likely the order of an
island's joint constraints, which Bullet sorts by island with an unstable sort over all
robots of the world. Hence the default stays 1 (tests/test_engines_pybullet_shared.py).

The robot is loaded from the very URDF every tool reads (PyBullet parses ``<capsule>``
natively), re-rendered per env only to carry that env's masses and centres of mass,
and — because PyBullet has no joint armature — with each motor's reflected rotor
inertia added to its child link's inertia about the joint axis. That is the rotor
modelled as inertia the joint must accelerate, which is what keeps the explicit
200 Hz PD on the light wrist stable, as MuJoCo's native ``armature`` does there.
PyBullet's default link damping (0.04) is removed so both engines dissipate alike.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import tempfile
from itertools import chain
from operator import itemgetter
from pathlib import Path

import numpy as np
from lxml import etree


@contextlib.contextmanager
def _quiet_stdout():
    """PyBullet's C core prints its build time and argv on import and connect; keep the
    CLI's output clean (only around those two calls)."""
    import ctypes

    libc = ctypes.CDLL(None)
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
        yield
    finally:
        libc.fflush(None)  # C stdio buffers what PyBullet printed; drop it into devnull
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved:
            os.close(fd)


with _quiet_stdout():
    import pybullet as pb  # noqa: E402
    from pybullet_utils.bullet_client import BulletClient  # noqa: E402

from brachia_cli.engines.base import (  # noqa: E402
    Contact,
    Engine,
)
from brachia_cli.errors import BrachiaError  # noqa: E402
from brachia_cli.robot.model import RobotModel  # noqa: E402

#: floor slab half extents (m): far wider than any course, thick enough not to tunnel
_FLOOR_HALF = (50.0, 50.0, 0.5)
#: envs one client can hold apart: one collision filter bit each (Bullet's masks are int32)
MAX_ENVS_PER_CLIENT = 32
#: the floor collides with every env's group
_ALL_GROUPS = -1
#: where a bar slot a new course leaves over waits (``set_courses``): below the floor
#: slab, where no robot reaches (static bodies never collide with each other)
_PARKED = (0.0, 0.0, -100.0)


def _bar_size(bar) -> tuple[float, float, float, float]:
    """What a bar body's collision shapes are made of: diameter, length, end caps."""
    return bar.diameter, bar.length, bar.end_caps.diameter, bar.end_caps.thickness


def _group_bit(slot: int) -> int:
    """The collision filter group of the env in ``slot`` of its client, as the signed
    32-bit int PyBullet takes (bit 31 is the sign)."""
    return -(1 << 31) if slot == 31 else 1 << slot


def render_urdf(robot: RobotModel, masses=None, coms=None) -> str:
    """The robot URDF with per-link masses/COMs and armature folded into link inertia."""
    tree = etree.fromstring(robot.urdf_path.read_bytes())
    axis_of = {j.child: (np.abs(j.axis).argmax(), j.actuator.armature) for j in robot.joints}
    index = {link.name: i for i, link in enumerate(robot.links)}
    for el in tree.iter("link"):
        name = el.get("name")
        i = index[name]
        link = robot.links[i]
        inertial = el.find("inertial")
        mass = link.mass if masses is None else float(masses[i])
        com = link.com if coms is None else np.asarray(coms[i], dtype=float)
        inertial.find("mass").set("value", repr(mass))
        inertial.find("origin").set("xyz", " ".join(repr(float(v)) for v in com))
        inertial.find("origin").set("rpy", "0 0 0")
        diag = np.diag(link.inertia) * (mass / link.mass)
        if name in axis_of:
            # the rotor about the joint axis; half of it on the two other axes is the
            # least that keeps the tensor physical (PyBullet zeroes tensors that break
            # the triangle inequality)
            k, armature = axis_of[name]
            diag = diag + 0.5 * armature
            diag[k] += 0.5 * armature
        inertia = inertial.find("inertia")
        for key, value in zip(("ixx", "iyy", "izz"), diag, strict=True):
            inertia.set(key, repr(float(value)))
    return etree.tostring(tree, encoding="unicode")


def _rot_from_xyzw(orn: np.ndarray) -> np.ndarray:
    """(M, 4) x y z w -> (M, 3, 3), the very operations of Bullet's
    ``btMatrix3x3::setRotation`` (what ``getMatrixFromQuaternion`` runs), so that the
    batched frames are bit-identical to PyBullet's own."""
    x, y, z, w = orn.T
    s = 2.0 / (x * x + y * y + z * z + w * w)
    xs, ys, zs = x * s, y * s, z * s
    wx, wy, wz = w * xs, w * ys, w * zs
    xx, xy, xz = x * xs, x * ys, x * zs
    yy, yz, zz = y * ys, y * zs, z * zs
    return np.stack([1.0 - (yy + zz), xy - wz, xz + wy,
                     xy + wz, 1.0 - (xx + zz), yz - wx,
                     xz - wy, yz + wx, 1.0 - (xx + yy)], axis=-1).reshape(-1, 3, 3)


def _floats(rows, fields, count: int) -> np.ndarray:
    """Gather ``fields`` of every tuple in ``rows`` into a float array (count, len(fields))
    in one pass: PyBullet answers with nested tuples, and one conversion over all envs
    costs far less than a numpy call per env."""
    get = itemgetter(*fields)
    flat = chain.from_iterable(map(get, rows)) if len(fields) > 1 else map(get, rows)
    return np.fromiter(flat, dtype=np.float64,
                       count=count * len(fields)).reshape(count, len(fields))


def _vectors(rows, fields, count: int, width: int = 3) -> np.ndarray:
    """Like :func:`_floats` for tuple-valued fields: (count, len(fields), width)."""
    get = itemgetter(*fields)
    flat = chain.from_iterable(chain.from_iterable(map(get, rows)) if len(fields) > 1
                               else map(get, rows))
    return np.fromiter(flat, dtype=np.float64,
                       count=count * len(fields) * width).reshape(count, len(fields), width)


class PyBulletEngine(Engine):
    """Envs packed ``pybullet_envs_per_client`` to a DIRECT client. The hot path
    (``step``, ``state``) calls ``pybullet``'s functions directly with
    ``physicsClientId`` (``BulletClient`` runs Python on every attribute access), makes
    the one C call per env per field PyBullet requires (one ``stepSimulation`` per
    client), and does all arithmetic in numpy over all envs at once."""

    name = "pybullet"

    def _build(self) -> None:
        per_client = int(self.config.pybullet_envs_per_client)
        if not 1 <= per_client <= MAX_ENVS_PER_CLIENT:
            raise BrachiaError(
                f"EngineConfig.pybullet_envs_per_client must be 1-{MAX_ENVS_PER_CLIENT} "
                f"(one collision filter bit per env), got {per_client}")
        self._tmp = tempfile.TemporaryDirectory(prefix="brachia_pb_")
        self._urdf_paths: dict[bytes, str] = {}
        n = self.num_envs
        # env e lives in client e // per_client, collision group bit e % per_client
        self._client_of_env = np.arange(n) // per_client  # (N,)
        self._group = [_group_bit(e % per_client) for e in range(n)]
        self.clients: list[BulletClient] = []  # env e's client (shared), for cold paths
        self._cids: list[int] = []  # env e's client id, for the hot path
        self._step_cids: list[int] = []  # every client once
        self._own_clients: list[BulletClient] = []
        self.robots: list[int] = []
        self._bar_bodies: list[list[int]] = []  # per env: capsule, cap, cap of each slot
        self._bar_sizes: list[list[tuple]] = []  # per env: the shapes' sizes of each slot
        self._base_com = np.zeros((n, 3))
        self._masses = np.tile([link.mass for link in self.robot.links], (n, 1))
        self._coms = np.tile(np.stack([link.com for link in self.robot.links]), (n, 1, 1))
        self._friction = np.full(n, self.config.contact.friction)
        self._softness = np.full(n, np.nan)  # (N,) set_contact_softness; NaN: never set
        self._fixtures: dict[int, int] = {}
        bar_of_body: list[dict[int, int]] = []  # per client: body id -> bar index
        for e, course in enumerate(self.courses):
            if e % per_client == 0:
                bar_of_body.append({})
                self._own_clients.append(self._new_client())
                self._step_cids.append(self._own_clients[-1]._client)
            self.clients.append(self._own_clients[-1])
            self._cids.append(self._own_clients[-1]._client)
            self._bar_bodies.append([])
            self._bar_sizes.append([])
            for b, bar in enumerate(course.bars):
                self._add_bar(e, b, bar, bar_of_body[-1])
            self.robots.append(-1)
            self._load_robot(e)
        # (clients, max bar body id + 1): the bar index of each bar body, -1 if none (a
        # body id names one body of one env in its client)
        width = 1 + max((max(t) for t in bar_of_body if t), default=0)
        self._bar_of_body = np.full((len(bar_of_body), width), -1, dtype=np.int64)
        for k, table in enumerate(bar_of_body):
            for body, b in table.items():
                self._bar_of_body[k, body] = b
        c = self.clients[0]
        names = [c.getJointInfo(self.robots[0], i)[1].decode()
                 for i in range(c.getNumJoints(self.robots[0]))]
        self._jidx = [names.index(n) for n in self.robot.joint_names]
        self._on_line = np.zeros((self.num_envs, len(self._jidx)), dtype=bool)  # (N, 10)
        link_names = [c.getJointInfo(self.robots[0], i)[12].decode()
                      for i in range(c.getNumJoints(self.robots[0]))]
        self._link_of_index = {-1: self.robot.torso_link}
        self._link_of_index.update({i: n for i, n in enumerate(link_names)})
        self._hand_idx = [link_names.index(h.link) for h in self.robot.hooks]
        # PyBullet link index + 1 -> hand (0 left, 1 right) / forearm side, -1 if neither
        self._hand_of_link = np.full(len(link_names) + 1, -1, dtype=np.int64)
        self._forearm_of_link = np.full(len(link_names) + 1, -1, dtype=np.int64)
        for k, h in enumerate(self.robot.hooks):
            self._hand_of_link[link_names.index(h.link) + 1] = k
        for k, name in enumerate(self.robot.forearm_links):
            self._forearm_of_link[link_names.index(name) + 1] = k

    def _new_client(self) -> BulletClient:
        with _quiet_stdout():
            c = BulletClient(connection_mode=pb.DIRECT)
        c.setGravity(0, 0, -9.81)
        shared = self.config.pybullet_envs_per_client > 1
        if shared:
            # every island solved on its own: Bullet batches islands of fewer constraints
            # into one solver call, whose early stop (the residual threshold) would then
            # depend on all of them
            c.setPhysicsEngineParameter(minimumSolverIslandSize=1)
        c.setPhysicsEngineParameter(
            fixedTimeStep=self.config.sim_dt,
            numSubSteps=0,
            numSolverIterations=self.config.contact.pybullet_solver_iterations,
            erp=self.config.contact.pybullet_erp,
            contactERP=self.config.contact.pybullet_erp,
            frictionERP=self.config.contact.pybullet_erp,
            # sorts the contact pairs (and an island's contacts) by body creation order,
            # not by the order they happened to appear in
            deterministicOverlappingPairs=1,
            enableFileCaching=0,
        )
        if self.config.floor:
            # a static box, top face at z = 0, not a GEOM_PLANE: a plane body costs
            # ~6 MiB per client in PyBullet (measured), a box nothing measurable. One
            # slab for all the client's envs: static bodies join no simulation island.
            slab = c.createCollisionShape(pb.GEOM_BOX, halfExtents=list(_FLOOR_HALF))
            floor = c.createMultiBody(0, slab, basePosition=[0.0, 0.0, -_FLOOR_HALF[2]])
            c.changeDynamics(floor, -1, lateralFriction=1.0)
            if shared:
                c.setCollisionFilterGroupMask(floor, -1, _ALL_GROUPS, _ALL_GROUPS)
        return c

    @staticmethod
    def _bar_poses(bar) -> tuple[list, list]:
        """The orientation of a bar's bodies and the positions of the capsule and its
        two caps. Shapes lie along z: z is turned onto the bar axis (x by -90 deg, then
        yaw)."""
        orn = pb.getQuaternionFromEuler([-math.pi / 2, 0.0, bar.yaw])
        axis = np.asarray(bar.axis)
        reach = 0.5 * bar.length + 0.5 * bar.end_caps.thickness
        caps = [list(np.asarray(bar.center) + sign * reach * axis) for sign in (-1.0, 1.0)]
        return orn, [bar.center, *caps]

    def _add_bar(self, e: int, b: int, bar, bar_of_body: dict[int, int]) -> None:
        c = self.clients[e]
        orn, positions = self._bar_poses(bar)
        shape = c.createCollisionShape(pb.GEOM_CAPSULE, radius=bar.radius, height=bar.length)
        caps = bar.end_caps
        cap_shape = c.createCollisionShape(pb.GEOM_CYLINDER, radius=0.5 * caps.diameter,
                                           height=caps.thickness)
        for pos, kind in zip(positions, (shape, cap_shape, cap_shape), strict=True):
            body = c.createMultiBody(0, kind, basePosition=pos, baseOrientation=orn)
            bar_of_body[body] = b
            self._bar_bodies[e].append(body)
        self._bar_sizes[e].append(_bar_size(bar))
        for body_id in self._bar_bodies[e][-3:]:
            # PyBullet multiplies the two bodies' coefficients: bars carry 1, hooks carry mu
            c.changeDynamics(body_id, -1, lateralFriction=1.0)
            if self.config.pybullet_envs_per_client > 1:  # one client per env: no filter,
                # as before (a filter re-adds the object: same physics, other round-off)
                c.setCollisionFilterGroupMask(body_id, -1, self._group[e], self._group[e])

    def _urdf_for(self, e: int) -> str:
        """The rendered URDF for env ``e``'s masses and COMs, written once per distinct
        set (every env starts nominal: one file, not one lxml render per env). A path
        always holds the same text, so PyBullet's cache by path cannot serve stale data."""
        key = self._masses[e].tobytes() + self._coms[e].tobytes()
        path = self._urdf_paths.get(key)
        if path is None:
            path = str(Path(self._tmp.name) / f"robot_{len(self._urdf_paths)}.urdf")
            Path(path).write_text(render_urdf(self.robot, self._masses[e], self._coms[e]))
            self._urdf_paths[key] = path
        return path

    def _load_robot(self, e: int) -> None:
        c = self.clients[e]
        if self.robots[e] >= 0:
            c.removeBody(self.robots[e])
        body = c.loadURDF(self._urdf_for(e), basePosition=[0, 0, 1],
                          flags=pb.URDF_USE_INERTIA_FROM_FILE | pb.URDF_MAINTAIN_LINK_ORDER)
        self.robots[e] = body
        self._base_com[e] = self._coms[e, 0]
        n = c.getNumJoints(body)
        for link in range(-1, n):
            c.changeDynamics(body, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                             lateralFriction=float(self._friction[e]))
            if self.config.pybullet_envs_per_client > 1:
                # this env's bars and the floor only, never another env's robot or bars
                c.setCollisionFilterGroupMask(body, link, self._group[e], self._group[e])
        c.setJointMotorControlArray(body, list(range(n)), pb.VELOCITY_CONTROL, forces=[0.0] * n)
        if np.isfinite(self._softness[e]):  # set before this reload (set_link_inertials)
            for link in self._hand_idx:
                c.changeDynamics(body, link, **self._contact_dynamics(self._softness[e]))

    # ------------------------------------------------------------------ hooks
    def _read_joints(self):
        get, jidx, n = pb.getJointStates, self._jidx, self.num_envs
        states = [get(body, jidx, physicsClientId=c)
                  for c, body in zip(self._cids, self.robots, strict=True)]
        # each joint answers (q, qd, reaction wrench, applied torque): take the first two
        qqd = _floats(chain.from_iterable(states), (0, 1), n * 10).reshape(n, 10, 2)
        return qqd[..., 0].copy(), qqd[..., 1].copy()

    def _write_torques(self, tau):
        ctrl, jidx, mode = pb.setJointMotorControlArray, self._jidx, pb.TORQUE_CONTROL
        for c, body, t in zip(self._cids, self.robots, tau.tolist(), strict=True):
            ctrl(body, jidx, mode, forces=t, physicsClientId=c)

    #: the motor model's line is capped at the no-load speed (:meth:`_write_motor`)
    caps_at_no_load_speed = True

    def _write_motor(self, torque, damping, qd):
        """The motor model's command. PyBullet has no implicit joint damping, and the
        line's slope applied explicitly for a whole 5 ms step drives a light joint past
        its no-load speed. A joint on the line therefore gets PyBullet's velocity motor
        (a constraint, solved with every other force in the step) toward the line's
        no-load speed, its force capped at the line's torque at the step's start: a
        heavy joint gets that torque, as explicitly, and a light one no more than brings
        it to the no-load speed. The rest get their torque."""
        tau = torque - damping * qd  # the line at the step's start speed
        line = damping > 0  # (N, 10)
        w0 = self.robot.no_load_speed * self.supply_scale[:, None]  # (N, 10)
        velocity, jidx = pb.VELOCITY_CONTROL, self._jidx
        for e in np.flatnonzero((line | self._on_line).any(axis=1)):
            c, body = self._cids[e], self.robots[e]
            target = np.where(torque[e] > 0, w0[e], -w0[e]) * line[e]
            force = np.abs(tau[e]) * line[e]  # 0: the velocity motor off
            pb.setJointMotorControlArray(body, jidx, velocity, targetVelocities=target.tolist(),
                                         forces=force.tolist(), physicsClientId=c)
        self._on_line = line
        self._write_torques(np.where(line, 0.0, tau))
        return tau

    def _step_physics(self):
        step = pb.stepSimulation
        for c in self._step_cids:  # steps every env of the client
            step(physicsClientId=c)

    def _read_bodies(self):
        n, pairs = self.num_envs, list(zip(self._cids, self.robots, strict=True))
        pose = [pb.getBasePositionAndOrientation(b, physicsClientId=c) for c, b in pairs]
        vel = [pb.getBaseVelocity(b, physicsClientId=c) for c, b in pairs]
        links = [pb.getLinkStates(b, self._hand_idx, computeLinkVelocity=1,
                                  computeForwardKinematics=1, physicsClientId=c)
                 for c, b in pairs]
        com = _vectors(pose, (0,), n)[:, 0]  # (N, 3) torso centre of mass
        orn = _vectors(pose, (1,), n, width=4)[:, 0]  # (N, 4) x y z w
        v_com, w = np.moveaxis(_vectors(vel, (0, 1), n), 1, 0)  # (N, 3) each
        rot = _rot_from_xyzw(orn)
        arm = (rot @ self._base_com[:, :, None])[..., 0]  # (N, 3) link origin -> COM
        # per hand: COM position, frame position, COM velocity, angular velocity
        hand = _vectors(chain.from_iterable(links), (0, 4, 6, 7), 2 * n).reshape(n, 2, 4, 3)
        hand_orn = _vectors(chain.from_iterable(links), (5,), 2 * n, width=4)[:, 0]
        hand_com, hand_pos, v_hand, w_hand = np.moveaxis(hand, 2, 0)  # (N, 2, 3) each
        return {
            "base_pos": com - arm,  # link origin, not the COM
            "base_quat": orn[:, [3, 0, 1, 2]],
            "base_lin_vel": v_com - np.cross(w, arm),
            "base_ang_vel": w,
            "hand_pos": hand_pos,
            "hand_rot": _rot_from_xyzw(hand_orn).reshape(n, 2, 3, 3),
            "hand_lin_vel": v_hand + np.cross(w_hand, hand_pos - hand_com),
            "hand_ang_vel": w_hand,
        }

    def _contact_arrays(self) -> dict[str, np.ndarray]:
        """Every robot-bar contact of every env as flat arrays (M contacts): env, bar,
        PyBullet link index, normal force and the force of the bar on the robot."""
        per_env = [pb.getContactPoints(bodyA=b, physicsClientId=c)
                   for c, b in zip(self._cids, self.robots, strict=True)]
        points = list(chain.from_iterable(per_env))
        m = len(points)
        env = np.repeat(np.arange(self.num_envs), [len(p) for p in per_env])
        ids = np.fromiter(chain.from_iterable(map(itemgetter(2, 3), points)), dtype=np.int64,
                          count=2 * m).reshape(m, 2)  # (M, 2) body B, link A
        body, link = ids[:, 0], ids[:, 1]
        width = self._bar_of_body.shape[1]
        table = self._bar_of_body[self._client_of_env[env], np.minimum(body, width - 1)]
        bar = np.where(body < width, table, -1)
        # normal force, lateral friction 1 and 2, and their directions (M, 3) / (M, 3, 3)
        mag = _floats(points, (9, 10, 12), m)
        dirs = _vectors(points, (7, 11, 13), m)
        # normalOnB points from the bar to the robot: the force the bar exerts on it
        force = (mag[:, 0, None] * dirs[:, 0] + mag[:, 1, None] * dirs[:, 1]
                 + mag[:, 2, None] * dirs[:, 2])
        keep = bar >= 0
        return {"env": env[keep], "bar": bar[keep], "link": link[keep],
                "normal_force": mag[keep, 0], "force": force[keep]}

    def _read_contacts(self):
        c = self._contact_arrays()
        return [Contact(int(e), self._link_of_index[int(k)], self._link_of_index[int(k)],
                        int(b), f, float(fn))
                for e, b, k, fn, f in zip(c["env"], c["bar"], c["link"], c["normal_force"],
                                          c["force"], strict=True)]

    def _contact_tables(self):
        """The base class's contact tables, summed by numpy over all envs instead of one
        Python step per :class:`Contact` (the same sums, in the same order:
        ``np.add.at`` adds sequentially)."""
        n = self.num_envs
        c = self._contact_arrays()
        hand = self._hand_of_link[c["link"] + 1]
        side = self._forearm_of_link[c["link"] + 1]
        on_hand, on_forearm = hand >= 0, (hand < 0) & (side >= 0)
        env_h, hand_h = c["env"][on_hand], hand[on_hand]
        touch = np.zeros((n, 2), dtype=bool)
        touch[env_h, hand_h] = True
        force = np.zeros((n, 2, 3))
        np.add.at(force, (env_h, hand_h), c["force"][on_hand])
        normal = np.zeros((n, 2, self.bar_centre.shape[1]))  # normal force per (hand, bar)
        np.add.at(normal, (env_h, hand_h, c["bar"][on_hand]), c["normal_force"][on_hand])
        forearm = np.zeros((n, 2), dtype=bool)
        forearm[c["env"][on_forearm], side[on_forearm]] = True
        return touch, force, normal, forearm

    def _write_state(self, env_ids, base_pos, base_quat, base_lin_vel, base_ang_vel, q, qd):
        env_ids = np.asarray(env_ids, dtype=int)
        orn = (base_quat / np.linalg.norm(base_quat, axis=1, keepdims=True))[:, [1, 2, 3, 0]]
        arm = (_rot_from_xyzw(orn) @ self._base_com[env_ids, :, None])[..., 0]  # (K, 3)
        com = (base_pos + arm).tolist()
        v_com = (base_lin_vel + np.cross(base_ang_vel, arm)).tolist()
        jidx = self._jidx
        rows = zip(env_ids.tolist(), orn.tolist(), com, v_com, base_ang_vel.tolist(),
                   q[:, :, None].tolist(), qd[:, :, None].tolist(), strict=True)
        for e, o, p, v, w, qe, qde in rows:
            c, body = self._cids[e], self.robots[e]
            pb.resetBasePositionAndOrientation(body, p, o, physicsClientId=c)
            pb.resetBaseVelocity(body, v, w, physicsClientId=c)
            pb.resetJointStatesMultiDof(body, jidx, qe, qde, physicsClientId=c)

    def _write_courses(self, env_ids, courses) -> None:
        """Each slot's bodies are moved to the new bar (PyBullet resets a static body's
        pose in ~6 us). A slot the env has no bodies for yet gets them, once; a slot the
        course leaves over is parked below the floor. PyBullet cannot resize a shape: a
        new size would cost a new body (~0.3 ms each, measured) and a shape PyBullet never
        frees once a body has used it, so a bar of another size is refused."""
        for e, course in zip(env_ids, courses, strict=True):
            for b, bar in enumerate(course.bars[:len(self._bar_sizes[e])]):
                if _bar_size(bar) != self._bar_sizes[e][b]:
                    have = "/".join(f"{v:g}" for v in self._bar_sizes[e][b])
                    want = "/".join(f"{v:g}" for v in _bar_size(bar))
                    raise BrachiaError(
                        f"engine pybullet: env {e} bar {b}: course {course.name!r} has a bar "
                        f"of {want} m (diameter/length/cap diameter/cap thickness) where the "
                        f"engine's is {have} m; PyBullet cannot resize a bar, so build the "
                        "engine with these sizes or use --engine mujoco")
        for e, course in zip(env_ids, courses, strict=True):
            cid, slots = self._cids[e], len(self._bar_sizes[e])
            for b, bar in enumerate(course.bars):
                if b >= slots:
                    added: dict[int, int] = {}
                    self._add_bar(e, b, bar, added)
                    self._index_bar_bodies(e, added)
                    continue
                orn, positions = self._bar_poses(bar)
                for body, pos in zip(self._bar_bodies[e][3 * b:3 * b + 3], positions,
                                     strict=True):
                    pb.resetBasePositionAndOrientation(body, pos, orn, physicsClientId=cid)
            for body in self._bar_bodies[e][3 * len(course.bars):]:
                pb.resetBasePositionAndOrientation(body, _PARKED, (0.0, 0.0, 0.0, 1.0),
                                                   physicsClientId=cid)

    def _index_bar_bodies(self, e: int, bar_of_body: dict[int, int]) -> None:
        """Enter new bar bodies of env ``e`` in the body -> bar table of its client."""
        width = 1 + max(bar_of_body)
        if width > self._bar_of_body.shape[1]:
            grown = np.full((len(self._bar_of_body), width), -1, dtype=np.int64)
            grown[:, :self._bar_of_body.shape[1]] = self._bar_of_body
            self._bar_of_body = grown
        for body, b in bar_of_body.items():
            self._bar_of_body[self._client_of_env[e], body] = b

    def set_fixture(self, env_ids, enabled):
        for e in np.atleast_1d(env_ids):
            c, body = self.clients[e], self.robots[e]
            old = self._fixtures.pop(int(e), None)
            if old is not None:
                c.removeConstraint(old)
            if enabled:
                pos, orn = c.getBasePositionAndOrientation(body)
                self._fixtures[int(e)] = c.createConstraint(
                    body, -1, -1, -1, pb.JOINT_FIXED, [0, 0, 0], [0, 0, 0], pos,
                    childFrameOrientation=orn)
                c.changeConstraint(self._fixtures[int(e)], maxForce=1e5)

    def set_friction(self, env_ids, friction):
        for e, mu in zip(np.atleast_1d(env_ids), np.atleast_1d(friction), strict=True):
            self._friction[e] = mu
            c, body = self.clients[e], self.robots[e]
            for link in range(-1, c.getNumJoints(body)):
                c.changeDynamics(body, link, lateralFriction=float(mu))

    def _contact_dynamics(self, scale: float) -> dict[str, float]:
        """A hand link's contact stiffness and damping at softness ``scale``: the
        stiffness is ``ContactConfig.pybullet_stiffness / scale``, the damping chosen so
        that the contact's ERP stays ``pybullet_erp`` (Bullet makes a contact with
        stiffness k and damping c a constraint of ERP dt k / (dt k + c) and CFM
        1 / (dt k + c)), so a softness scales the CFM alone."""
        contact, dt = self.config.contact, self.config.sim_dt
        k = contact.pybullet_stiffness / float(scale)
        return {"contactStiffness": k,
                "contactDamping": k * dt * (1.0 / contact.pybullet_erp - 1.0)}

    def _write_contact_softness(self, env_ids, scale) -> None:
        """Each hand link (the hooks: their only collisions) gets the stiffness and
        damping of :meth:`_contact_dynamics`; a bar keeps Bullet's default (stiffness
        infinite, damping 0.1 N s/m, added), so the pair is the hand's. PyBullet cannot
        take the setting back: from the first call on the env's contact is this one
        (kept when its robot is reloaded)."""
        for e, s in zip(env_ids, scale, strict=True):
            self._softness[e] = s
            c, body = self.clients[e], self.robots[e]
            for link in self._hand_idx:
                c.changeDynamics(body, link, **self._contact_dynamics(s))

    def set_link_masses(self, env_ids, masses):
        self.set_link_inertials(env_ids, masses=masses)

    def set_link_coms(self, env_ids, coms):
        self.set_link_inertials(env_ids, coms=coms)

    def set_link_inertials(self, env_ids, masses=None, coms=None):
        """PyBullet cannot move a link's inertial frame in place: each env's robot is
        reloaded once with its new masses and centres of mass, keeping its state (in a
        shared client only that env's robot; its body id may change)."""
        env_ids = [int(e) for e in np.atleast_1d(env_ids)]
        if masses is not None:
            self._masses[env_ids] = np.asarray(masses).reshape(len(env_ids), -1)
        if coms is not None:
            self._coms[env_ids] = np.asarray(coms).reshape(len(env_ids), -1, 3)
        q, qd = self._read_joints()
        bodies = self._read_bodies()
        for e in env_ids:
            self._load_robot(e)
        self._write_state(env_ids, bodies["base_pos"][env_ids], bodies["base_quat"][env_ids],
                          bodies["base_lin_vel"][env_ids], bodies["base_ang_vel"][env_ids],
                          q[env_ids], qd[env_ids])
        self._state = None

    def close(self) -> None:
        for c in self._own_clients:
            try:
                c.disconnect()
            except pb.error:
                pass
        self.clients = []
        self._own_clients = []
        self._cids = []
        self._step_cids = []
        self._tmp.cleanup()
