"""MuJoCo adapter: one MjModel per env (each env has its own course), built by code.

The robot's MuJoCo model is generated from the URDF-backed :class:`RobotModel` with
``MjSpec`` — never maintained by hand beside it. Armature (reflected rotor inertia) is
MuJoCo's native joint ``armature``. PD runs outside the engine (shared
:func:`~brachia_cli.engines.base.pd_torque`), applied through unit-gear motors whose
``ctrlrange`` is the motor torque limit.
"""

from __future__ import annotations

import mujoco
import numpy as np

from brachia_cli.course.model import Course
from brachia_cli.engines.base import Contact, Engine, EngineConfig
from brachia_cli.robot.kinematics import quat_from_matrix
from brachia_cli.robot.model import RobotModel

ROBOT_GROUP, WORLD_GROUP = 1, 2  # contype/conaffinity bits: robot collides with world only


def _pose(T: np.ndarray) -> tuple[list[float], list[float]]:
    return list(T[:3, 3]), list(quat_from_matrix(T[:3, :3]))


def _add_collision(body, col, config: EngineConfig, is_hook: bool, rgba) -> None:
    pos, quat = _pose(col.origin)
    kwargs = {}
    if col.kind == "capsule":
        kwargs = {"type": mujoco.mjtGeom.mjGEOM_CAPSULE, "size": [col.size[0], col.size[1] / 2, 0]}
    elif col.kind == "cylinder":
        kwargs = {"type": mujoco.mjtGeom.mjGEOM_CYLINDER, "size": [col.size[0], col.size[1] / 2, 0]}
    elif col.kind == "box":
        kwargs = {"type": mujoco.mjtGeom.mjGEOM_BOX, "size": [s / 2 for s in col.size]}
    elif col.kind == "sphere":
        kwargs = {"type": mujoco.mjtGeom.mjGEOM_SPHERE, "size": [col.size[0], 0, 0]}
    g = body.add_geom(name=col.name, pos=pos, quat=quat, contype=ROBOT_GROUP,
                      conaffinity=WORLD_GROUP, rgba=rgba, **kwargs)
    g.friction = [config.contact.friction, 0.005, 0.0001]
    if is_hook:
        g.solref = list(config.contact.mujoco_solref)
        g.solimp = list(config.contact.mujoco_solimp)


def build_spec(robot: RobotModel, course: Course, config: EngineConfig) -> mujoco.MjSpec:
    """The MuJoCo model of the robot hanging on ``course``, generated from the robot."""
    spec = mujoco.MjSpec()
    spec.modelname = f"{robot.name}_{course.name}"
    spec.option.timestep = config.sim_dt
    spec.option.gravity = [0.0, 0.0, -9.81]
    spec.compiler.degree = False  # joint ranges are radians, as in the URDF
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 720
    world = spec.worldbody
    world.add_light(pos=[0, 0, 5], dir=[0, 0, -1], diffuse=[0.8, 0.8, 0.8])
    if config.floor:
        world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[50, 50, 0.1],
                       contype=WORLD_GROUP, conaffinity=ROBOT_GROUP, rgba=[0.8, 0.8, 0.75, 1])
    for b, bar in enumerate(course.bars):
        c = np.asarray(bar.center)
        a = np.asarray(bar.axis)
        half = 0.5 * bar.length
        g = world.add_geom(name=f"bar{b}", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                           fromto=list(c - half * a) + list(c + half * a), size=[bar.radius, 0, 0],
                           contype=WORLD_GROUP, conaffinity=ROBOT_GROUP, rgba=[0.6, 0.6, 0.65, 1])
        g.friction = [config.contact.friction, 0.005, 0.0001]
        g.solref = list(config.contact.mujoco_solref)
        g.solimp = list(config.contact.mujoco_solimp)
        caps = bar.end_caps
        for end, sign in enumerate((-1.0, 1.0)):
            p = c + sign * (half + 0.5 * caps.thickness) * a
            world.add_geom(name=f"bar{b}_cap{end}", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                           fromto=list(p - 0.5 * caps.thickness * a)
                           + list(p + 0.5 * caps.thickness * a),
                           size=[0.5 * caps.diameter, 0, 0], contype=WORLD_GROUP,
                           conaffinity=ROBOT_GROUP, rgba=[0.3, 0.3, 0.35, 1])

    # the test-bench stand: a mocap body the torso can be welded to (inactive by default)
    world.add_body(name="fixture", mocap=True, pos=[0, 0, 1])
    hook_geoms = {name for h in robot.hooks for name in h.collisions}
    bodies = {}
    torso = robot.link(robot.torso_link)
    body = world.add_body(name=torso.name, pos=[0, 0, 1])
    body.add_freejoint(name="root")
    bodies[torso.name] = body
    _set_inertial(body, torso)
    for col in torso.collisions:
        _add_collision(body, col, config, False, [0.25, 0.35, 0.55, 1])
    for joint in robot.joints:
        link = robot.link(joint.child)
        pos, quat = _pose(joint.origin)
        body = bodies[joint.parent].add_body(name=link.name, pos=pos, quat=quat)
        bodies[link.name] = body
        _set_inertial(body, link)
        body.add_joint(name=joint.name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=list(joint.axis),
                       range=[joint.lower, joint.upper], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                       armature=joint.actuator.armature, damping=0.0)
        for col in link.collisions:
            is_hook = col.name in hook_geoms
            rgba = [0.85, 0.55, 0.1, 1] if is_hook else [0.7, 0.7, 0.72, 1]
            _add_collision(body, col, config, is_hook, rgba)
        limit = min(joint.effort, joint.actuator.torque)
        spec.add_actuator(name=joint.name, target=joint.name,
                          trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[1, 0, 0, 0, 0, 0],
                          ctrlrange=[-limit, limit], ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE)
    weld = spec.add_equality(name="fixture", type=mujoco.mjtEq.mjEQ_WELD, name1=torso.name,
                             name2="fixture", objtype=mujoco.mjtObj.mjOBJ_BODY)
    weld.active = False
    weld.solref = [0.01, 1.0]
    weld.solimp = [0.99, 0.999, 0.001, 0.5, 2.0]
    return spec


def _set_inertial(body, link) -> None:
    body.explicitinertial = True
    body.mass = link.mass
    body.ipos = list(link.com)
    inertia = link.inertia
    body.fullinertia = [inertia[0, 0], inertia[1, 1], inertia[2, 2],
                        inertia[0, 1], inertia[0, 2], inertia[1, 2]]


class MujocoEngine(Engine):
    name = "mujoco"

    def _build(self) -> None:
        self.models: list[mujoco.MjModel] = []
        self.datas: list[mujoco.MjData] = []
        for course in self.courses:
            model = build_spec(self.robot, course, self.config).compile()
            self.models.append(model)
            self.datas.append(mujoco.MjData(model))
        m = self.models[0]
        nid = mujoco.mj_name2id
        self._qadr = np.array([m.jnt_qposadr[nid(m, mujoco.mjtObj.mjOBJ_JOINT, j)]
                               for j in self.robot.joint_names])
        self._vadr = np.array([m.jnt_dofadr[nid(m, mujoco.mjtObj.mjOBJ_JOINT, j)]
                               for j in self.robot.joint_names])
        self._act = np.array([nid(m, mujoco.mjtObj.mjOBJ_ACTUATOR, j)
                              for j in self.robot.joint_names])
        self._link_body = np.array([nid(m, mujoco.mjtObj.mjOBJ_BODY, link.name)
                                    for link in self.robot.links])
        self._torso = self._link_body[0]
        self._hands = np.array([nid(m, mujoco.mjtObj.mjOBJ_BODY, h.link) for h in self.robot.hooks])
        self._hook_geoms = np.array([nid(m, mujoco.mjtObj.mjOBJ_GEOM, g)
                                     for h in self.robot.hooks for g in h.collisions])
        # geom id -> (robot link, geom name) or bar index, per env (bar counts differ)
        self._geom_link = {}
        for link in self.robot.links:
            for col in link.collisions:
                self._geom_link[nid(m, mujoco.mjtObj.mjOBJ_GEOM, col.name)] = (link.name, col.name)
        self._geom_bar = []
        self._bar_geoms = []
        for model, course in zip(self.models, self.courses, strict=True):
            table, ids = {}, []
            for b in range(len(course.bars)):
                for suffix in ("", "_cap0", "_cap1"):
                    gid = nid(model, mujoco.mjtObj.mjOBJ_GEOM, f"bar{b}{suffix}")
                    table[gid] = b
                    ids.append(gid)
            self._geom_bar.append(table)
            self._bar_geoms.append(np.array(ids))
        self._nominal_inertia = m.body_inertia.copy()
        self._nominal_mass = m.body_mass.copy()
        self._force6 = np.zeros(6)
        self._vel6 = np.zeros(6)

    def _read_joints(self):
        q = np.stack([d.qpos[self._qadr] for d in self.datas])
        qd = np.stack([d.qvel[self._vadr] for d in self.datas])
        return q, qd

    def _write_torques(self, tau):
        for d, t in zip(self.datas, tau, strict=True):
            d.ctrl[self._act] = t

    def _step_physics(self):
        for m, d in zip(self.models, self.datas, strict=True):
            mujoco.mj_step(m, d)

    def _read_bodies(self):
        n = self.num_envs
        out = {k: np.zeros((n, 3)) for k in ("base_pos", "base_lin_vel", "base_ang_vel")}
        out["base_quat"] = np.zeros((n, 4))
        out["hand_pos"] = np.zeros((n, 2, 3))
        out["hand_rot"] = np.zeros((n, 2, 3, 3))
        out["hand_lin_vel"] = np.zeros((n, 2, 3))
        out["hand_ang_vel"] = np.zeros((n, 2, 3))
        for e, (m, d) in enumerate(zip(self.models, self.datas, strict=True)):
            out["base_pos"][e] = d.qpos[0:3]
            out["base_quat"][e] = d.qpos[3:7]
            out["base_lin_vel"][e] = d.qvel[0:3]
            rot = d.xmat[self._torso].reshape(3, 3)
            out["base_ang_vel"][e] = rot @ d.qvel[3:6]  # free-joint angular velocity is local
            for k, body in enumerate(self._hands):
                out["hand_pos"][e, k] = d.xpos[body]
                out["hand_rot"][e, k] = d.xmat[body].reshape(3, 3)
                # 6D velocity (angular; linear) at the body's centre of mass, world axes
                mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, int(body), self._vel6, 0)
                w, v_com = self._vel6[:3], self._vel6[3:]
                out["hand_ang_vel"][e, k] = w
                out["hand_lin_vel"][e, k] = v_com + np.cross(w, d.xpos[body] - d.xipos[body])
        return out

    def _read_contacts(self):
        contacts = []
        for e, (m, d) in enumerate(zip(self.models, self.datas, strict=True)):
            bars = self._geom_bar[e]
            for i in range(d.ncon):
                c = d.contact[i]
                g1, g2 = int(c.geom1), int(c.geom2)
                if g1 in bars and g2 in self._geom_link:
                    bar, robot_geom, sign = bars[g1], g2, 1.0  # force on geom2
                elif g2 in bars and g1 in self._geom_link:
                    bar, robot_geom, sign = bars[g2], g1, -1.0
                else:
                    continue
                mujoco.mj_contactForce(m, d, i, self._force6)
                frame = c.frame.reshape(3, 3)
                force = sign * (frame.T @ self._force6[:3])
                link, geom = self._geom_link[robot_geom]
                contacts.append(Contact(e, link, geom, bar, force, float(self._force6[0])))
        return contacts

    def _write_state(self, env_ids, base_pos, base_quat, base_lin_vel, base_ang_vel, q, qd):
        for k, e in enumerate(env_ids):
            m, d = self.models[e], self.datas[e]
            mujoco.mj_resetData(m, d)
            d.qpos[0:3] = base_pos[k]
            d.qpos[3:7] = base_quat[k] / np.linalg.norm(base_quat[k])
            d.qpos[self._qadr] = q[k]
            mujoco.mj_kinematics(m, d)
            rot = d.xmat[self._torso].reshape(3, 3)
            d.qvel[0:3] = base_lin_vel[k]
            d.qvel[3:6] = rot.T @ base_ang_vel[k]
            d.qvel[self._vadr] = qd[k]
            mujoco.mj_forward(m, d)

    def set_fixture(self, env_ids, enabled):
        for e in np.atleast_1d(env_ids):
            m, d = self.models[e], self.datas[e]
            if enabled:
                d.mocap_pos[0] = d.xpos[self._torso]
                d.mocap_quat[0] = d.xquat[self._torso]
            d.eq_active[0] = 1 if enabled else 0
            mujoco.mj_forward(m, d)

    def set_friction(self, env_ids, friction):
        for e, mu in zip(np.atleast_1d(env_ids), np.atleast_1d(friction), strict=True):
            m = self.models[e]
            m.geom_friction[self._hook_geoms, 0] = mu
            m.geom_friction[self._bar_geoms[e], 0] = mu

    def set_link_masses(self, env_ids, masses):
        for e, row in zip(np.atleast_1d(env_ids), np.atleast_2d(masses), strict=True):
            m = self.models[e]
            scale = row / self._nominal_mass[self._link_body]
            m.body_mass[self._link_body] = row
            nominal = self._nominal_inertia[self._link_body]
            m.body_inertia[self._link_body] = nominal * scale[:, None]
            mujoco.mj_setConst(m, self.datas[e])

    def set_link_coms(self, env_ids, coms):
        rows_all = np.asarray(coms).reshape(-1, len(self.robot.links), 3)
        for e, rows in zip(np.atleast_1d(env_ids), rows_all, strict=True):
            m = self.models[e]
            m.body_ipos[self._link_body] = rows
            mujoco.mj_setConst(m, self.datas[e])
