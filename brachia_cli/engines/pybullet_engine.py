"""PyBullet adapter: one DIRECT physics client per env (several robots in one PyBullet
world give no per-robot saving; separate clients or processes scale linearly).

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

from brachia_cli.engines.base import Contact, Engine  # noqa: E402
from brachia_cli.robot.model import RobotModel  # noqa: E402


def _xyzw_to_wxyz(q) -> np.ndarray:
    return np.array([q[3], q[0], q[1], q[2]])


def _wxyz_to_xyzw(q) -> list[float]:
    return [float(q[1]), float(q[2]), float(q[3]), float(q[0])]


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


class PyBulletEngine(Engine):
    name = "pybullet"

    def _build(self) -> None:
        self._tmp = tempfile.TemporaryDirectory(prefix="brachia_pb_")
        self.clients: list[BulletClient] = []
        self.robots: list[int] = []
        self._bar_of_body: list[dict[int, int]] = []
        self._bar_bodies: list[list[int]] = []
        self._base_com = np.zeros((self.num_envs, 3))
        self._masses = np.tile([link.mass for link in self.robot.links], (self.num_envs, 1))
        self._coms = np.tile(np.stack([link.com for link in self.robot.links]),
                             (self.num_envs, 1, 1))
        self._friction = np.full(self.num_envs, self.config.contact.friction)
        for e, course in enumerate(self.courses):
            with _quiet_stdout():
                c = BulletClient(connection_mode=pb.DIRECT)
            c.setGravity(0, 0, -9.81)
            c.setPhysicsEngineParameter(
                fixedTimeStep=self.config.sim_dt,
                numSubSteps=0,
                numSolverIterations=self.config.contact.pybullet_solver_iterations,
                erp=self.config.contact.pybullet_erp,
                contactERP=self.config.contact.pybullet_erp,
                frictionERP=self.config.contact.pybullet_erp,
                deterministicOverlappingPairs=1,
                enableFileCaching=0,
            )
            self.clients.append(c)
            self._bar_of_body.append({})
            self._bar_bodies.append([])
            if self.config.floor:
                plane = c.createCollisionShape(pb.GEOM_PLANE)
                floor = c.createMultiBody(0, plane)
                c.changeDynamics(floor, -1, lateralFriction=1.0)
            for b, bar in enumerate(course.bars):
                self._add_bar(e, b, bar)
            self.robots.append(-1)
            self._load_robot(e)
        c = self.clients[0]
        names = [c.getJointInfo(self.robots[0], i)[1].decode()
                 for i in range(c.getNumJoints(self.robots[0]))]
        self._jidx = [names.index(n) for n in self.robot.joint_names]
        link_names = [c.getJointInfo(self.robots[0], i)[12].decode()
                      for i in range(c.getNumJoints(self.robots[0]))]
        self._link_of_index = {-1: self.robot.torso_link}
        self._link_of_index.update({i: n for i, n in enumerate(link_names)})
        self._hand_idx = [link_names.index(h.link) for h in self.robot.hooks]

    def _add_bar(self, e: int, b: int, bar) -> None:
        c = self.clients[e]
        # shapes lie along z: turn z onto the bar axis (x by -90 deg, then yaw)
        orn = c.getQuaternionFromEuler([-math.pi / 2, 0.0, bar.yaw])
        shape = c.createCollisionShape(pb.GEOM_CAPSULE, radius=bar.radius, height=bar.length)
        body = c.createMultiBody(0, shape, basePosition=bar.center, baseOrientation=orn)
        self._bar_of_body[e][body] = b
        self._bar_bodies[e].append(body)
        axis = np.asarray(bar.axis)
        caps = bar.end_caps
        cap_shape = c.createCollisionShape(pb.GEOM_CYLINDER, radius=0.5 * caps.diameter,
                                           height=caps.thickness)
        for sign in (-1.0, 1.0):
            pos = np.asarray(bar.center) + sign * (0.5 * bar.length + 0.5 * caps.thickness) * axis
            cap = c.createMultiBody(0, cap_shape, basePosition=list(pos), baseOrientation=orn)
            self._bar_of_body[e][cap] = b
            self._bar_bodies[e].append(cap)
        for body_id in self._bar_bodies[e][-3:]:
            # PyBullet multiplies the two bodies' coefficients: bars carry 1, hooks carry mu
            c.changeDynamics(body_id, -1, lateralFriction=1.0)

    def _load_robot(self, e: int) -> None:
        c = self.clients[e]
        if self.robots[e] >= 0:
            c.removeBody(self.robots[e])
        # a fresh name per load: PyBullet caches files it has read by path
        self._loads = getattr(self, "_loads", 0) + 1
        path = Path(self._tmp.name) / f"robot_{e}_{self._loads}.urdf"
        path.write_text(render_urdf(self.robot, self._masses[e], self._coms[e]))
        body = c.loadURDF(str(path), basePosition=[0, 0, 1],
                          flags=pb.URDF_USE_INERTIA_FROM_FILE | pb.URDF_MAINTAIN_LINK_ORDER)
        self.robots[e] = body
        self._base_com[e] = self._coms[e, 0]
        n = c.getNumJoints(body)
        for link in range(-1, n):
            c.changeDynamics(body, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                             lateralFriction=float(self._friction[e]))
        c.setJointMotorControlArray(body, list(range(n)), pb.VELOCITY_CONTROL, forces=[0.0] * n)

    # ------------------------------------------------------------------ hooks
    def _read_joints(self):
        q = np.empty((self.num_envs, 10))
        qd = np.empty((self.num_envs, 10))
        for e, (c, body) in enumerate(zip(self.clients, self.robots, strict=True)):
            states = c.getJointStates(body, self._jidx)
            q[e] = [s[0] for s in states]
            qd[e] = [s[1] for s in states]
        return q, qd

    def _write_torques(self, tau):
        for c, body, t in zip(self.clients, self.robots, tau, strict=True):
            c.setJointMotorControlArray(body, self._jidx, pb.TORQUE_CONTROL, forces=t.tolist())

    def _step_physics(self):
        for c in self.clients:
            c.stepSimulation()

    def _read_bodies(self):
        n = self.num_envs
        out = {k: np.zeros((n, 3)) for k in ("base_pos", "base_lin_vel", "base_ang_vel")}
        out["base_quat"] = np.zeros((n, 4))
        out["hand_pos"] = np.zeros((n, 2, 3))
        out["hand_rot"] = np.zeros((n, 2, 3, 3))
        out["hand_lin_vel"] = np.zeros((n, 2, 3))
        out["hand_ang_vel"] = np.zeros((n, 2, 3))
        for e, (c, body) in enumerate(zip(self.clients, self.robots, strict=True)):
            com, orn = c.getBasePositionAndOrientation(body)
            v_com, w = c.getBaseVelocity(body)
            rot = np.asarray(c.getMatrixFromQuaternion(orn)).reshape(3, 3)
            arm = rot @ self._base_com[e]
            out["base_pos"][e] = np.asarray(com) - arm  # link origin, not the COM
            out["base_quat"][e] = _xyzw_to_wxyz(orn)
            out["base_ang_vel"][e] = w
            out["base_lin_vel"][e] = np.asarray(v_com) - np.cross(w, arm)
            links = c.getLinkStates(body, self._hand_idx, computeLinkVelocity=1,
                                    computeForwardKinematics=1)
            for k, ls in enumerate(links):
                frame_pos = np.asarray(ls[4])
                out["hand_pos"][e, k] = frame_pos
                out["hand_rot"][e, k] = np.asarray(c.getMatrixFromQuaternion(ls[5])).reshape(3, 3)
                w_link = np.asarray(ls[7])
                out["hand_ang_vel"][e, k] = w_link
                out["hand_lin_vel"][e, k] = np.asarray(ls[6]) + np.cross(
                    w_link, frame_pos - np.asarray(ls[0]))
        return out

    def _read_contacts(self):
        contacts = []
        for e, (c, body) in enumerate(zip(self.clients, self.robots, strict=True)):
            bars = self._bar_of_body[e]
            for pt in c.getContactPoints(bodyA=body):
                bar = bars.get(pt[2])
                if bar is None:
                    continue
                link = self._link_of_index[pt[3]]
                normal_force = float(pt[9])
                # normalOnB points from the bar to the robot: the force the bar exerts on it
                force = (normal_force * np.asarray(pt[7]) + pt[10] * np.asarray(pt[11])
                         + pt[12] * np.asarray(pt[13]))
                contacts.append(Contact(e, link, link, bar, force, normal_force))
        return contacts

    def _write_state(self, env_ids, base_pos, base_quat, base_lin_vel, base_ang_vel, q, qd):
        for k, e in enumerate(env_ids):
            c, body = self.clients[e], self.robots[e]
            orn = _wxyz_to_xyzw(base_quat[k] / np.linalg.norm(base_quat[k]))
            rot = np.asarray(c.getMatrixFromQuaternion(orn)).reshape(3, 3)
            arm = rot @ self._base_com[e]
            c.resetBasePositionAndOrientation(body, list(base_pos[k] + arm), orn)
            c.resetBaseVelocity(body, list(base_lin_vel[k] + np.cross(base_ang_vel[k], arm)),
                                list(base_ang_vel[k]))
            for j, idx in enumerate(self._jidx):
                c.resetJointState(body, idx, float(q[k, j]), float(qd[k, j]))

    def set_fixture(self, env_ids, enabled):
        if not hasattr(self, "_fixtures"):
            self._fixtures = {}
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

    def set_link_masses(self, env_ids, masses):
        self.set_link_inertials(env_ids, masses=masses)

    def set_link_coms(self, env_ids, coms):
        self.set_link_inertials(env_ids, coms=coms)

    def set_link_inertials(self, env_ids, masses=None, coms=None):
        """PyBullet cannot move a link's inertial frame in place: each env's robot is
        reloaded once with its new masses and centres of mass, keeping its state."""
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
        for c in self.clients:
            try:
                c.disconnect()
            except pb.error:
                pass
        self.clients = []
        self._tmp.cleanup()
