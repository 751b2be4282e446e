"""MuJoCo adapter: one MjModel per env (each env has its own course), built by code.

The robot's MuJoCo model is generated from the URDF-backed :class:`RobotModel` with
``MjSpec`` — never maintained by hand beside it. Armature (reflected rotor inertia) is
MuJoCo's native joint ``armature``.

Two ways to run the 200 Hz PD (``EngineConfig.pd``):

- ``"engine"`` (default): the PD is a MuJoCo actuator per joint (gain kp, bias -kp q - kd
  q-dot, force range the motor torque limit: exactly :func:`~brachia_cli.engines.base.
  pd_torque`), and one ``mujoco.rollout`` call steps every env through the whole policy
  period on MuJoCo's own threads. State comes back as arrays: the physics state, and
  sensors for the hands' frames and the hook-bar contacts. Nothing runs per env in
  Python on this path.
- ``"python"``: the shared PD in Python, written as torques to unit-gear motors each
  physics step (the HIL, whose motors run their own PD from CAN commands, and the
  reference the engine path is tested against).

Time convention (both modes report one instant): on the engine path every reported
field — joints, torso, hands, contacts, torques — is the state at the start of the last
physics step, when the last PD torque was computed (as a real robot reads its sensors
before it commands). The next step continues from the end of the period.
"""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco import rollout

from brachia_cli.course.model import Course
from brachia_cli.engines.base import Contact, Engine, EngineConfig
from brachia_cli.errors import BrachiaError
from brachia_cli.robot.kinematics import quat_from_matrix
from brachia_cli.robot.model import RobotModel
from brachia_cli.robot.rotations import quat_to_rot
from brachia_cli.threads import available_cores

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


#: contact slots read per hand (the strongest contacts first); a hook on a bar has a few
CONTACT_SLOTS = 8
_FOUND, _FORCE, _POS = 1, 2, 16  # mjtConDataField bits of a contact sensor's data
_REDUCE_MAXFORCE, _REDUCE_NETFORCE = 2, 3


#: contype bit of the bar end caps in the MJX variant (MJX has no box-cylinder test: the
#: torso box leaves this bit out of its conaffinity, every other robot geom has it)
CAP_GROUP = 4
#: MJX variant: padding bars collide like real ones (every world must have the same
#: contact pairs) but sit this far below the floor, where nothing reaches them
PAD_DEPTH = 100.0


def build_spec(robot: RobotModel, course: Course, config: EngineConfig,
               num_bars: int | None = None, mjx: bool = False) -> mujoco.MjSpec:
    """The MuJoCo model of the robot hanging on ``course``, generated from the robot.

    Bars are static bodies under one ``course`` body, so that contact sensors can match
    "any bar" as that subtree. ``num_bars`` pads the course with inert, invisible bars, so
    that every env's model has the same sizes and one batched rollout steps them all.

    ``mjx`` builds the variant MJX can run (brachia_cli/engines/mjx_engine.py): no
    contact sensors (MJX has none that match a subtree; the engine reads its contacts
    directly), padding bars far below the floor instead of without collisions, and the
    torso box not colliding with the bar end caps (no box-cylinder test in MJX; the caps
    are at the bar ends, beyond the hands, where the torso does not go).
    """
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
    bars = world.add_body(name="course")
    padded = list(course.bars)
    if num_bars is not None and num_bars > len(padded):
        padded += [course.bars[-1]] * (num_bars - len(padded))
    for b, bar in enumerate(padded):
        real = b < len(course.bars)
        group = WORLD_GROUP if real or mjx else 0
        alpha = 1.0 if real else 0.0
        body = bars.add_body(name=f"bar{b}")
        c = np.asarray(bar.center) - (0.0 if real or not mjx else [0.0, 0.0, PAD_DEPTH])
        a = np.asarray(bar.axis)
        half = 0.5 * bar.length
        g = body.add_geom(name=f"bar{b}", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                          fromto=list(c - half * a) + list(c + half * a), size=[bar.radius, 0, 0],
                          contype=group, conaffinity=ROBOT_GROUP if real or mjx else 0,
                          rgba=[0.6, 0.6, 0.65, alpha])
        g.friction = [config.contact.friction, 0.005, 0.0001]
        g.solref = list(config.contact.mujoco_solref)
        g.solimp = list(config.contact.mujoco_solimp)
        caps = bar.end_caps
        for end, sign in enumerate((-1.0, 1.0)):
            p = c + sign * (half + 0.5 * caps.thickness) * a
            body.add_geom(name=f"bar{b}_cap{end}", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                          fromto=list(p - 0.5 * caps.thickness * a)
                          + list(p + 0.5 * caps.thickness * a),
                          size=[0.5 * caps.diameter, 0, 0],
                          contype=CAP_GROUP if mjx else group,
                          conaffinity=0 if mjx else (ROBOT_GROUP if real else 0),
                          rgba=[0.3, 0.3, 0.35, alpha])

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
    for j, joint in enumerate(robot.joints):  # torque motors: the python PD path's ctrl
        limit = min(joint.effort, joint.actuator.torque)
        if robot.has_motor_model:  # on the torque-speed line the ctrl is +-stall x supply
            limit = 2.0 * float(robot.stall_torque[j])
        spec.add_actuator(name=joint.name, target=joint.name,
                          trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[1, 0, 0, 0, 0, 0],
                          ctrlrange=[-limit, limit], ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE)
    for joint, kp, kd in zip(robot.joints, robot.kp, robot.kd, strict=True):
        # the PD as an actuator: force = kp ctrl - kp q - kd q-dot, clipped to the motor's
        # torque limit -- pd_torque() term for term, with ctrl the target angle
        limit = min(joint.effort, joint.actuator.torque)
        spec.add_actuator(name=f"{joint.name}_pd", target=joint.name,
                          trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[1, 0, 0, 0, 0, 0],
                          gaintype=mujoco.mjtGain.mjGAIN_FIXED,
                          gainprm=[float(kp)] + [0.0] * 9,
                          biastype=mujoco.mjtBias.mjBIAS_AFFINE,
                          biasprm=[0.0, -float(kp), -float(kd)] + [0.0] * 7,
                          ctrllimited=mujoco.mjtLimited.mjLIMITED_FALSE,
                          forcerange=[-limit, limit],
                          forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE)
    if mjx:
        for g in spec.geoms:
            if g.contype == ROBOT_GROUP and g.type != mujoco.mjtGeom.mjGEOM_BOX:
                g.conaffinity = WORLD_GROUP | CAP_GROUP
    _add_sensors(spec, robot, contact=not mjx)
    weld = spec.add_equality(name="fixture", type=mujoco.mjtEq.mjEQ_WELD, name1=torso.name,
                             name2="fixture", objtype=mujoco.mjtObj.mjOBJ_BODY)
    weld.active = False
    weld.solref = [0.01, 1.0]
    weld.solimp = [0.99, 0.999, 0.001, 0.5, 2.0]
    return spec


#: MuJoCo's tolerance when its BVH builder compares lengths (mjEPS)
_BVH_EPS = 1e-14


def bar_geometry(courses: list[Course], num_bars: int) -> dict[str, np.ndarray]:
    """The bar geoms ``build_spec`` compiles for each course (its C-engine variant), as
    arrays: K courses, B = ``num_bars`` slots (padding: copies of the course's last bar,
    ``real`` False), three geoms a slot (the capsule, cap 0, cap 1) in the frame of the
    bar's body, which is the world's. What the compiler derives from ``fromto`` (position,
    orientation, half length) and from the sizes (the local bounding box ``aabb`` and
    sphere ``rbound`` the broadphase reads) is computed as MuJoCo's compiler does it;
    tests/test_engine_set_courses.py checks every model field against a fresh compile."""
    rows = [list(c.bars) + [c.bars[-1]] * (num_bars - len(c.bars)) for c in courses]
    table = np.array([[(*bar.center, *bar.axis, bar.length, bar.diameter, bar.end_caps.diameter,
                        bar.end_caps.thickness) for bar in row] for row in rows],
                     dtype=np.float64).reshape(len(courses), num_bars, 10)  # (K, B, 10)
    c, a = table[..., 0:3], table[..., 3:6]
    half, thick = 0.5 * table[..., 6:7], table[..., 9:10]  # (K, B, 1)
    radius = 0.5 * table[..., [7, 8, 8]]  # (K, B, 3): the capsule's, the caps'
    # fromto of each geom, with build_spec's own arithmetic: (K, B, 3 geoms, 3)
    ends = [c + sign * (half + 0.5 * thick) * a for sign in (-1.0, 1.0)]
    start = np.stack([c - half * a, *(p - 0.5 * thick * a for p in ends)], 2)
    stop = np.stack([c + half * a, *(p + 0.5 * thick * a for p in ends)], 2)
    pos = 0.5 * (start + stop)
    down = start - stop  # the compiler turns the geom's z onto from - to
    length = np.linalg.norm(down, axis=-1)
    axis = np.stack([-down[..., 1], down[..., 0], np.zeros_like(length)], -1) / length[..., None]
    turn = np.arctan2(np.linalg.norm(axis, axis=-1), down[..., 2] / length)
    quat = np.concatenate([np.cos(0.5 * turn)[..., None],
                           axis * np.sin(0.5 * turn)[..., None]], -1)
    hl = 0.5 * length  # (K, B, 3) half lengths
    capsule = np.array([True, False, False])  # the bar; its caps are cylinders
    size = np.stack([radius, hl, np.zeros_like(hl)], -1)
    extent = np.where(capsule, hl + radius, hl)
    aabb = np.concatenate([np.zeros_like(pos), np.stack([radius, radius, extent], -1)], -1)
    rbound = np.where(capsule, radius + hl, np.sqrt(radius ** 2 + hl ** 2))
    real = np.arange(num_bars)[None, :] < np.array([len(c.bars) for c in courses])[:, None]
    return {"geom_pos": pos, "geom_quat": quat, "geom_size": size, "geom_aabb": aabb,
            "geom_rbound": rbound, "real": real}


def _box(pos, quat, aabb) -> np.ndarray:
    """(..., 6) min and max corners, in the body frame, of geoms' local boxes (centred on
    the geom: the reach of a turned box along each axis is |R| times its half sizes)."""
    rot = quat_to_rot(quat.reshape(-1, 4)).reshape(*quat.shape[:-1], 3, 3)
    reach = (np.abs(rot) * aabb[..., None, 3:]).sum(-1)
    return np.concatenate([pos - reach, pos + reach], -1)


def _longest(box) -> np.ndarray:
    """The axis MuJoCo's BVH builder splits a box along: the longest edge, by mjEPS."""
    edge = box[..., 3:] - box[..., :3]
    axis = np.where(edge[..., 1] >= edge[..., 0] + _BVH_EPS, 1, 0)
    pick = np.take_along_axis(edge, axis[..., None], -1)[..., 0]
    return np.where(edge[..., 2] >= pick + _BVH_EPS, 2, axis)


def bar_bvh(geometry: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Each bar body's bounding-volume hierarchy (MuJoCo's midphase) as its compiler
    builds it over the three geoms: the root, the leaf lowest along the root's longest
    axis, the node of the other two, their two leaves (pre-order). Returns the nodes'
    boxes (K, B, 5, 6) as centre and half sizes, and which geom of the slot each leaf of
    nodes 1, 3 and 4 holds (K, B, 3)."""
    pos = geometry["geom_pos"]
    box = _box(pos, geometry["geom_quat"], geometry["geom_aabb"])  # (K, B, 3, 6)

    def union(boxes):
        return np.concatenate([boxes[..., :3].min(-2), boxes[..., 3:].max(-2)], -1)

    def along(axis, which):  # position of the geoms ``which`` (K, B, M) along ``axis``
        picked = np.take_along_axis(pos, which[..., None], 2)  # (K, B, M, 3)
        return np.take_along_axis(picked, axis[..., None, None], 3)[..., 0]

    root = union(box)
    order = np.argsort(along(_longest(root), np.broadcast_to([0, 1, 2], pos.shape[:3])), -1,
                       kind="stable")
    rest = order[..., 1:]  # (K, B, 2)
    pair = union(np.take_along_axis(box, rest[..., None], 2))
    rest = np.take_along_axis(rest, np.argsort(along(_longest(pair), rest), -1,
                                               kind="stable"), -1)
    leaves = np.concatenate([order[..., :1], rest], -1)  # nodes 1, 3, 4
    leaf = np.take_along_axis(box, leaves[..., None], 2)
    nodes = np.stack([root, leaf[..., 0, :], pair, leaf[..., 1, :], leaf[..., 2, :]], 2)
    low, high = nodes[..., :3], nodes[..., 3:]
    return np.concatenate([0.5 * (high + low), 0.5 * (high - low)], -1), leaves


def _add_sensors(spec: mujoco.MjSpec, robot: RobotModel, contact: bool = True) -> None:
    """What the engine path reads back: hand frames, hook-bar and forearm-bar contacts
    (bars as the ``course`` subtree, so forces are those of the bars on the robot; left
    out with ``contact=False``) and the PD actuators' forces."""
    S, Obj = mujoco.mjtSensor, mujoco.mjtObj
    for k, hook in enumerate(robot.hooks):
        for kind, stype in (("pos", S.mjSENS_FRAMEPOS), ("quat", S.mjSENS_FRAMEQUAT),
                            ("linvel", S.mjSENS_FRAMELINVEL), ("angvel", S.mjSENS_FRAMEANGVEL)):
            spec.add_sensor(name=f"hand{k}_{kind}", type=stype, objtype=Obj.mjOBJ_XBODY,
                            objname=hook.link)
        if not contact:
            continue
        spec.add_sensor(name=f"hand{k}_net", type=S.mjSENS_CONTACT, objtype=Obj.mjOBJ_XBODY,
                        objname="course", reftype=Obj.mjOBJ_BODY, refname=hook.link,
                        intprm=[_FOUND | _FORCE, _REDUCE_NETFORCE, 1])
        spec.add_sensor(name=f"hand{k}_slots", type=S.mjSENS_CONTACT, objtype=Obj.mjOBJ_XBODY,
                        objname="course", reftype=Obj.mjOBJ_BODY, refname=hook.link,
                        intprm=[_FOUND | _FORCE | _POS, _REDUCE_MAXFORCE, CONTACT_SLOTS])
    for k, forearm in enumerate(robot.forearm_links if contact else ()):
        spec.add_sensor(name=f"forearm{k}", type=S.mjSENS_CONTACT, objtype=Obj.mjOBJ_XBODY,
                        objname="course", reftype=Obj.mjOBJ_BODY, refname=forearm,
                        intprm=[_FOUND, _REDUCE_NETFORCE, 1])
    for joint in robot.joints:
        spec.add_sensor(name=f"{joint.name}_pd_force", type=S.mjSENS_ACTUATORFRC,
                        objtype=Obj.mjOBJ_ACTUATOR, objname=f"{joint.name}_pd")


def _set_inertial(body, link) -> None:
    body.explicitinertial = True
    body.mass = link.mass
    body.ipos = list(link.com)
    inertia = link.inertia
    body.fullinertia = [inertia[0, 0], inertia[1, 1], inertia[2, 2],
                        inertia[0, 1], inertia[0, 2], inertia[1, 2]]


def set_model_indices(engine, m: mujoco.MjModel, num_bars: int) -> None:
    """The ids an adapter of a ``build_spec`` model looks fields up by (the MuJoCo and MJX
    engines share them): joint qpos/dof addresses and PD actuators in SPEC joint order,
    link bodies, hook geoms, bar geoms (each bar's capsule and caps), geom -> (link,
    collision name) and geom -> bar, and the nominal masses and inertias."""
    nid, Obj = mujoco.mj_name2id, mujoco.mjtObj
    joints = engine.robot.joint_names
    engine._qadr = np.array([m.jnt_qposadr[nid(m, Obj.mjOBJ_JOINT, j)] for j in joints])
    engine._vadr = np.array([m.jnt_dofadr[nid(m, Obj.mjOBJ_JOINT, j)] for j in joints])
    engine._servo = np.array([nid(m, Obj.mjOBJ_ACTUATOR, f"{j}_pd") for j in joints])
    engine._link_body = np.array([nid(m, Obj.mjOBJ_BODY, link.name)
                                  for link in engine.robot.links])
    engine._hook_geoms = np.array([nid(m, Obj.mjOBJ_GEOM, g)
                                   for h in engine.robot.hooks for g in h.collisions])
    # geom id -> (robot link, geom name) or bar index (the same ids in every env)
    engine._geom_link = {nid(m, Obj.mjOBJ_GEOM, col.name): (link.name, col.name)
                         for link in engine.robot.links for col in link.collisions}
    engine._geom_bar = {nid(m, Obj.mjOBJ_GEOM, f"bar{b}{suffix}"): b
                        for b in range(num_bars) for suffix in ("", "_cap0", "_cap1")}
    engine._bar_geoms = np.array(list(engine._geom_bar))
    engine._nominal_inertia = m.body_inertia.copy()
    engine._nominal_mass = m.body_mass.copy()


class MujocoEngine(Engine):
    name = "mujoco"
    implicit_motor_slope = True  # the line's slope is joint damping (implicit in Euler)

    def _build(self) -> None:
        if self.config.pd not in ("engine", "python"):
            raise BrachiaError(f"engine config pd: {self.config.pd!r} is not one of "
                               "'engine', 'python'")
        nb = max(len(c.bars) for c in self.courses)
        self._batched = self.config.pd == "engine"
        self.models: list[mujoco.MjModel] = [
            build_spec(self.robot, course, self.config, num_bars=nb).compile()
            for course in self.courses]
        m = self.models[0]
        # the python path keeps one MjData per env; the engine path keeps every env's
        # state in arrays and needs only a scratch MjData (all models have one size)
        self.datas: list[mujoco.MjData] = (
            [] if self._batched else [mujoco.MjData(model) for model in self.models])
        self._scratch = mujoco.MjData(m)
        nid = mujoco.mj_name2id
        set_model_indices(self, m, nb)
        self._act = np.array([nid(m, mujoco.mjtObj.mjOBJ_ACTUATOR, j)
                              for j in self.robot.joint_names])
        self._torso = self._link_body[0]
        self._hands = np.array([nid(m, mujoco.mjtObj.mjOBJ_BODY, h.link) for h in self.robot.hooks])
        self._force6 = np.zeros(6)
        self._vel6 = np.zeros(6)
        self._line_damping = np.zeros((self.num_envs, len(self.robot.joints)))  # (N, 10)
        for model in self.models:
            self._write_servo_gains(model, self.robot.kp, self.robot.kd)
        if self._batched:
            self._build_batched()

    # ------------------------------------------------------------ engine PD path
    def _build_batched(self) -> None:
        m, n = self.models[0], self.num_envs
        nb = self.bar_centre.shape[1]
        self._physics_spec = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
        user = mujoco.mjtState
        # what the rollout takes per env besides the physics state: the actuators' ctrl
        # (motors at zero, servos at the targets) and the stand (weld and mocap pose)
        self._control_spec = int(user.mjSTATE_CTRL.value | user.mjSTATE_EQ_ACTIVE.value
                                 | user.mjSTATE_MOCAP_POS.value | user.mjSTATE_MOCAP_QUAT.value)
        nstate = mujoco.mj_stateSize(m, self._physics_spec)
        ncontrol = mujoco.mj_stateSize(m, self._control_spec)
        # layout of a state vector: time, qpos, qvel, act, ... (mjtState order)
        self._qpos0 = 1
        self._qvel0 = 1 + m.nq
        # layout of a control vector: ctrl (nu), eq_active (neq), mocap_pos, mocap_quat
        self._eq0 = m.nu
        self._mocap0 = m.nu + m.neq
        self._physics = np.zeros((n, nstate))  # (N, nstate) where the next period starts
        self._reported = np.zeros((n, nstate))  # (N, nstate) the instant reported
        self._control = np.zeros((n, self.config.decimation, ncontrol))  # (N, steps, nctrl)
        self._warmstart = np.zeros((n, m.nv))  # every period starts the solver from zero
        self._state_out = np.zeros((n, self.config.decimation, nstate))
        self._sensor_out = np.zeros((n, self.config.decimation, m.nsensordata))
        self._state_step = np.zeros((n, 1, nstate))  # one physics step (the motor model)
        self._sensor_step = np.zeros((n, 1, m.nsensordata))
        self._sensors = np.zeros((n, m.nsensordata))  # (N, nsensordata) at the reported instant
        for e, model in enumerate(self.models):
            mujoco.mj_resetData(model, self._scratch)
            mujoco.mj_forward(model, self._scratch)
            self._capture(e)
            mujoco.mj_getState(model, self._scratch, self._control[e, 0], self._control_spec)
            self._control[e, 1:] = self._control[e, 0]
        counts = np.array([len(c.bars) for c in self.courses])
        self._bar_valid = np.arange(nb)[None, :] < counts[:, None]  # (N, B): not padding
        self._sensor_slices = {}
        for name in (
            *(f"hand{k}_{f}" for k in range(2)
              for f in ("pos", "quat", "linvel", "angvel", "net", "slots")),
            "forearm0", "forearm1",
        ):
            sensor = m.sensor(name)
            self._sensor_slices[name] = slice(int(sensor.adr[0]),
                                              int(sensor.adr[0] + sensor.dim[0]))
        first = m.sensor(f"{self.robot.joints[0].name}_pd_force").adr[0]
        self._servo_force = slice(int(first), int(first) + len(self.robot.joints))
        self.threads = resolve_threads(self.config.threads, n)
        self._thread_datas = [mujoco.MjData(m) for _ in range(max(1, self.threads))]
        # nthread 0 runs on the calling thread: no pool, no hand-over
        self._roller = rollout.Rollout(nthread=self.threads if self.threads > 1 else 0)

    def _capture(self, e: int) -> None:
        """Take env ``e``'s state and sensors from the scratch MjData (after
        ``mj_forward``)."""
        model, data = self.models[e], self._scratch
        mujoco.mj_getState(model, data, self._physics[e], self._physics_spec)
        self._reported[e] = self._physics[e]
        self._sensors[e] = data.sensordata

    def _restore(self, e: int) -> None:
        """Load env ``e``'s current state (and stand) into the scratch MjData."""
        model, data = self.models[e], self._scratch
        mujoco.mj_resetData(model, data)
        mujoco.mj_setState(model, data, self._physics[e], self._physics_spec)
        mujoco.mj_setState(model, data, self._control[e, 0], self._control_spec)
        return model, data

    def _env_data(self, e: int) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """Env ``e``'s model and an MjData holding its current state."""
        if self._batched:
            return self._restore(e)
        return self.models[e], self.datas[e]

    def step(self, q_target: np.ndarray | None = None):
        if not self._batched:
            return super().step(q_target)
        if q_target is not None:
            self.q_target[:] = q_target
        targets = self._period_targets()  # (D, N, 10)
        if self.config.motor_model:
            return self._step_motor_model(targets)
        self._control[:, :, self._servo] = targets.transpose(1, 0, 2)
        qvel = self._qvel0 + self._vadr  # state columns of the joints' velocities
        start = np.abs(self._physics[:, qvel])
        with self.timer.section("physics"):  # the PD runs inside
            self._roller.rollout(
                self.models, self._thread_datas, self._physics, self._control,
                control_spec=self._control_spec, skip_checks=True,
                nstep=self.config.decimation, initial_warmstart=self._warmstart,
                state=self._state_out, sensordata=self._sensor_out,
            )
        # report the start of the last physics step: the sensors were computed there
        if self.config.decimation > 1:
            self._reported[:] = self._state_out[:, -2]
        else:
            self._reported[:] = self._physics
        self._physics[:] = self._state_out[:, -1]
        self._qd_peak = np.maximum(start, np.abs(self._state_out[:, :, qvel]).max(axis=1))
        self._sensors[:] = self._sensor_out[:, -1]
        self._tau = self._sensors[:, self._servo_force].copy()
        self._time += self.config.policy_dt
        self._state = None
        return self.state

    def _step_motor_model(self, targets: np.ndarray):
        """The period with the motor model on: MuJoCo's actuators clip to a constant
        range, so the PD and the motors' answer to it (:meth:`RobotModel.motor_command`)
        run here in numpy for every env at once, each physics step: the torque to the
        torque motors, the line's slope as joint damping (implicit); one batched
        ``rollout`` per physics step. (The solver's warm start restarts from zero
        each physics step here, each period on the PD-actuator path.)"""
        qpos, qvel = self._qpos0 + self._qadr, self._qvel0 + self._vadr
        control = self._control[:, :1].copy()  # (N, 1, nctrl): stand and mocap as set
        peak = np.abs(self._physics[:, qvel])
        state, sensors = self._state_step, self._sensor_step
        for k in range(self.config.decimation):
            with self.timer.section("pd"):
                q, qd = self._physics[:, qpos], self._physics[:, qvel]
                demand = self.kp * (targets[k] - q) - self.kd * qd
                torque, damping = self.robot.motor_command(demand, qd, self.supply_scale)
                self._set_line_damping(damping)
                control[:, 0, self._act] = torque
                tau = torque - damping * qd
            with self.timer.section("physics"):
                self._roller.rollout(
                    self.models, self._thread_datas, self._physics, control,
                    control_spec=self._control_spec, skip_checks=True, nstep=1,
                    initial_warmstart=self._warmstart, state=state, sensordata=sensors)
            self._reported[:] = self._physics  # the start of this (at the end: the last) step
            self._physics[:] = state[:, 0]
            peak = np.maximum(peak, np.abs(self._physics[:, qvel]))
        self._qd_peak = peak
        self._sensors[:] = sensors[:, 0]
        self._tau = tau
        self._time += self.config.policy_dt
        self._state = None
        return self.state

    def _set_line_damping(self, damping: np.ndarray) -> None:
        """The torque-speed line's slope as each env's joint damping (N, 10), which
        MuJoCo's integrator applies implicitly: written only where it changed (a joint
        enters or leaves the line, rarely)."""
        changed = np.flatnonzero((damping != self._line_damping).any(axis=1))
        for e in changed:
            self.models[e].dof_damping[self._vadr] = damping[e]
        self._line_damping[changed] = damping[changed]

    def _write_motor(self, torque, damping, qd):
        self._set_line_damping(damping)
        self._write_torques(torque)
        return torque - damping * qd

    def _sensor(self, name: str) -> np.ndarray:
        return self._sensors[:, self._sensor_slices[name]]

    def _contact_tables(self):
        if not self._batched:
            return super()._contact_tables()
        n = self.num_envs
        net = np.stack([self._sensor(f"hand{k}_net") for k in range(2)], 1)  # (N, 2, 4)
        # found, force in the world frame (of the bars on the hand)
        slots = np.stack([self._sensor(f"hand{k}_slots") for k in range(2)], 1).reshape(
            n, 2, CONTACT_SLOTS, 7)  # found, force in the contact frame (normal first), pos
        filled = np.arange(CONTACT_SLOTS) < slots[:, :, :1, 0]  # (N, 2, K) in force order
        normal = _normal_by_bar(slots[..., 1], slots[..., 4:7], filled, self.bar_centre,
                                self.bar_axis, self.bar_half_length, self._bar_valid)
        forearm = np.stack([self._sensor(f"forearm{k}")[:, 0] > 0 for k in range(2)], 1)
        return net[..., 0] > 0, net[..., 1:4].copy(), normal, forearm

    # ------------------------------------------------------------------ hooks
    def _read_joints(self):
        if self._batched:
            s = self._reported
            return (s[:, self._qpos0 + self._qadr].copy(), s[:, self._qvel0 + self._vadr].copy())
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
        if self._batched:
            return self._read_bodies_batched()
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

    def _read_bodies_batched(self) -> dict[str, np.ndarray]:
        s = self._reported
        qpos = s[:, self._qpos0:self._qpos0 + 7]  # the free joint: torso position, quaternion
        qvel = s[:, self._qvel0:self._qvel0 + 6]  # linear (world), angular (torso frame)
        base_quat = qpos[:, 3:7] / np.linalg.norm(qpos[:, 3:7], axis=1, keepdims=True)
        rot = quat_to_rot(base_quat)  # (N, 3, 3)
        hand = lambda f: np.stack([self._sensor(f"hand{k}_{f}") for k in range(2)], 1)  # noqa: E731
        return {
            "base_pos": qpos[:, 0:3].copy(),
            "base_quat": base_quat,
            "base_lin_vel": qvel[:, 0:3].copy(),
            "base_ang_vel": np.einsum("nij,nj->ni", rot, qvel[:, 3:6]),
            "hand_pos": hand("pos"),  # (N, 2, 3) hand frame origins
            "hand_rot": quat_to_rot(hand("quat")),  # (N, 2, 3, 3)
            "hand_lin_vel": hand("linvel"),  # (N, 2, 3) at the frame origin, world
            "hand_ang_vel": hand("angvel"),
        }

    def _read_contacts(self):
        contacts = []
        for e, (m, d) in enumerate(zip(self.models, self.datas, strict=True)):
            bars = self._geom_bar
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
            # the whole state is written: no need to load the env's old one first
            m, d = self.models[e], (self._scratch if self._batched else self.datas[e])
            mujoco.mj_resetData(m, d)
            d.qpos[0:3] = base_pos[k]
            d.qpos[3:7] = base_quat[k] / np.linalg.norm(base_quat[k])
            d.qpos[self._qadr] = q[k]
            mujoco.mj_kinematics(m, d)
            rot = d.xmat[self._torso].reshape(3, 3)
            d.qvel[0:3] = base_lin_vel[k]
            d.qvel[3:6] = rot.T @ base_ang_vel[k]
            d.qvel[self._vadr] = qd[k]
            if self._batched:
                d.ctrl[self._servo] = q[k]
            mujoco.mj_forward(m, d)
            if self._batched:  # mj_resetData also let go of the stand
                self._capture(e)
                mujoco.mj_getState(m, d, self._control[e, 0], self._control_spec)
                self._control[e, 1:] = self._control[e, 0]

    def set_fixture(self, env_ids, enabled):
        for e in np.atleast_1d(env_ids):
            m, d = self._env_data(e)
            mujoco.mj_forward(m, d)
            if enabled:
                d.mocap_pos[0] = d.xpos[self._torso]
                d.mocap_quat[0] = d.xquat[self._torso]
            d.eq_active[0] = 1 if enabled else 0
            mujoco.mj_forward(m, d)
            if self._batched:
                control = np.zeros(self._control.shape[2])
                mujoco.mj_getState(m, d, control, self._control_spec)
                self._control[e, :, self._eq0:] = control[self._eq0:]

    def set_gains(self, env_ids, kp, kd) -> None:
        super().set_gains(env_ids, kp, kd)
        if self._batched:
            for e in np.atleast_1d(env_ids):
                self._write_servo_gains(self.models[e], self.kp[e], self.kd[e])

    def _write_servo_gains(self, model, kp, kd) -> None:
        """The PD actuators' gains; zero on the python path and with the motor model on
        (the torque motors carry the PD then)."""
        on = 1.0 if self.config.pd == "engine" and not self.config.motor_model else 0.0
        model.actuator_gainprm[self._servo, 0] = on * np.asarray(kp)
        model.actuator_biasprm[self._servo, 1] = -on * np.asarray(kp)
        model.actuator_biasprm[self._servo, 2] = -on * np.asarray(kd)

    def _write_courses(self, env_ids, courses) -> None:
        """Every env has its own MjModel: its bar geoms are moved and resized in place,
        with what MuJoCo's compiler derives from them (bounding boxes and spheres, the bar
        bodies' BVH and collision bits); padding slots are made inert as ``build_spec``
        makes them. A slot that was padding at build has no BVH: MuJoCo then tests its
        three geoms pair by pair, which finds the same contacts."""
        m = self.models[0]
        nb = self.bar_centre.shape[1]
        gids = self._bar_geoms.reshape(nb, 3)  # (B, 3): capsule, cap 0, cap 1 of each slot
        bodies = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"bar{b}")
                           for b in range(nb)])
        geometry = bar_geometry(courses, nb)
        nodes, leaves = bar_bvh(geometry)
        real = geometry["real"]  # (K, B)
        for k, e in enumerate(env_ids):
            model = self.models[e]
            for name in ("geom_pos", "geom_quat", "geom_size", "geom_aabb", "geom_rbound"):
                getattr(model, name)[gids] = geometry[name][k]
            on = real[k][:, None]  # (B, 1): the slot's geoms collide, and show
            model.geom_contype[gids] = np.where(on, WORLD_GROUP, 0)
            model.geom_conaffinity[gids] = np.where(on, ROBOT_GROUP, 0)
            model.geom_rgba[gids, 3] = np.where(on, 1.0, 0.0)
            model.body_contype[bodies] = np.where(real[k], WORLD_GROUP, 0)
            model.body_conaffinity[bodies] = np.where(real[k], ROBOT_GROUP, 0)
            tree = model.body_bvhadr[bodies] >= 0  # the slots real at build
            adr = model.body_bvhadr[bodies[tree]][:, None]
            model.bvh_aabb[adr + np.arange(5)] = nodes[k, tree]
            model.bvh_nodeid[adr + np.array([1, 3, 4])] = np.take_along_axis(
                gids[tree], leaves[k, tree], 1)
        if self._batched:
            self._bar_valid[env_ids] = real

    def set_friction(self, env_ids, friction):
        for e, mu in zip(np.atleast_1d(env_ids), np.atleast_1d(friction), strict=True):
            m = self.models[e]
            m.geom_friction[self._hook_geoms, 0] = mu
            m.geom_friction[self._bar_geoms, 0] = mu

    def _write_contact_softness(self, env_ids, scale) -> None:
        """A softness s scales the hook geoms' impedance softness (1 - d, of solimp's
        d0 and dmax) and the soft layer's width by s; solref stays at its time constant
        (0.01 s, 2 x sim_dt: MuJoCo raises a shorter one to that, so a stiffer contact
        cannot come from solref). The hook geoms take contact priority, so that a hook's
        contact with a bar uses the hook's parameters alone (at equal priority MuJoCo
        averages the two geoms' solimp); its friction is the same either way (hooks and
        bars carry the same coefficient), only a hook on the floor then gets the hook's
        friction instead of the floor's. s = 1 gives the nominal contact exactly."""
        d0, dmax, width, *shape = self.config.contact.mujoco_solimp
        if np.any(1.0 - scale * (1.0 - d0) <= 0.0):
            raise BrachiaError(f"engine mujoco: contact softness {scale.max():g} leaves no "
                               f"impedance with solimp d0 {d0:g} (ContactConfig)")
        for e, s in zip(env_ids, scale, strict=True):
            m = self.models[e]
            m.geom_solimp[self._hook_geoms] = [1.0 - s * (1.0 - d0), 1.0 - s * (1.0 - dmax),
                                               s * width, *shape]
            m.geom_priority[self._hook_geoms] = 1

    def set_link_masses(self, env_ids, masses):
        for e, row in zip(np.atleast_1d(env_ids), np.atleast_2d(masses), strict=True):
            m = self.models[e]
            scale = row / self._nominal_mass[self._link_body]
            m.body_mass[self._link_body] = row
            nominal = self._nominal_inertia[self._link_body]
            m.body_inertia[self._link_body] = nominal * scale[:, None]
            self._set_const(e)

    def set_link_coms(self, env_ids, coms):
        rows_all = np.asarray(coms).reshape(-1, len(self.robot.links), 3)
        for e, rows in zip(np.atleast_1d(env_ids), rows_all, strict=True):
            m = self.models[e]
            m.body_ipos[self._link_body] = rows
            self._set_const(e)

    def _set_const(self, e: int) -> None:
        """Recompute the model's derived constants; ``mj_setConst`` uses the MjData as
        its workspace, so the env's state is put back after it."""
        m, d = self._env_data(e)
        spec = mujoco.mjtState.mjSTATE_INTEGRATION.value
        saved = np.zeros(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, saved, spec)
        mujoco.mj_setConst(m, d)
        mujoco.mj_setState(m, d, saved, spec)
        mujoco.mj_forward(m, d)


    def close(self) -> None:
        roller = getattr(self, "_roller", None)
        if roller is not None and roller.rollout_ is not None:
            roller.close()


def _normal_by_bar(normal, pos, filled, bar_centre, bar_axis, bar_half_length,
                   valid) -> np.ndarray:
    """(N, 2, B) normal force per (hand, bar) from contact slots: ``normal`` (N, 2, K) N,
    ``pos`` (N, 2, K, 3) world, ``filled`` (N, 2, K) bool. A contact belongs to the bar
    whose axis segment is nearest (bars are 0.4 m apart and 3 cm thick; the caps sit on
    the axis), padding bars excluded. Only the filled slots are looked at."""
    out = np.zeros((bar_centre.shape[0], 2, bar_centre.shape[1]))
    env, hand, slot = np.nonzero(filled)  # (M,) each
    if len(env) == 0:
        return out
    axis = bar_axis[env]  # (M, B, 3)
    rel = pos[env, hand, slot][:, None, :] - bar_centre[env]
    half = bar_half_length[env]
    along = np.clip(np.einsum("mbi,mbi->mb", rel, axis), -half, half)
    off = rel - along[..., None] * axis
    dist = np.where(valid[env], np.einsum("mbi,mbi->mb", off, off), np.inf)
    np.add.at(out, (env, hand, dist.argmin(axis=1)), normal[env, hand, slot])
    return out


def resolve_threads(requested: int, num_envs: int) -> int:
    """Physics threads: as asked, else one per core this process may use (at most one
    per env). ``brachia train`` sets this together with torch's threads."""
    return max(1, min(requested or available_cores(), num_envs))
