"""The robot sees what training saw: one whole HIL run of the shipped default policy
(``brachia deploy --hil --course hw4 --policy default --phase auto --duration 7.5``, built
through :func:`open_deployment`), checked cycle by cycle against the task's own code.

The HIL records its true state after every physics step, which step each motor reply and
IMU sample reported, and every command as the motors decoded it (``HilRobot.record``).
The expected values come from the task's functions, never restated here: the actor
observation from :func:`imu_signals` and :func:`actor_observation` on the true state, the
targets from :meth:`BrachiationEnv.step` (eval's env of the policy), the gains from the
engine the policy trained in.

Tolerances, per field:

* q: one position code, ``mit.step(-p_max, p_max, 16)`` = 25 rad / 65535 (3.8e-4 rad);
  q-dot: one velocity code, 100 rad/s / 4095 (0.024 rad/s); the reply's codes truncate,
  so a decoded value is within one step of the true one;
* torso rate and gravity: the ``sim`` IMU (:class:`SimImu`) passes the simulator's sample
  through, no noise, no filter, one sample per physics step (200 Hz): float32 rounding;
* targets (before encoding): float32 rounding (the env computes in float32);
* commands as decoded: one code of each field (p 16 bits, v, kp, kd, t 12 bits over the
  motor's ranges);
* the phase: exact.
"""

from dataclasses import dataclass, field

import numpy as np
import pytest
import torch

from brachia_cli.course.resolve import resolve_course
from brachia_cli.deploy.hil import HilRecord
from brachia_cli.deploy.mit import KD_BITS, KP_BITS, P_BITS, T_BITS, V_BITS, step
from brachia_cli.deploy.setup import DeploySettings, open_deployment
from brachia_cli.task.observations import ACTOR_DIM, ACTOR_LAYOUT, actor_observation, imu_signals

DURATION_S = 7.5  # of policy control: --phase auto flips every 2.5 s, so phases 1, 0, 1
POLICY_HZ = 50
FLOAT32 = 2.0**-23
FIELDS = {name: slice(sum(n for _, n in ACTOR_LAYOUT[:k]), sum(n for _, n in ACTOR_LAYOUT[:k + 1]))
          for k, (name, _) in enumerate(ACTOR_LAYOUT)}


def f32_tolerance(x) -> np.ndarray:
    """A few float32 ulps of ``x``: what computing in float32 instead of float64 costs."""
    return 8 * FLOAT32 * np.maximum(1.0, np.abs(x))


@dataclass
class PolicyStep:
    time: float  # clock time of the cycle
    obs: np.ndarray  # (27,) what deploy fed the policy
    action: np.ndarray  # (10,) what the policy answered
    previous: np.ndarray  # (10,) deploy's target before this step
    target: np.ndarray  # (10,) deploy's target after it
    reply_stamps: np.ndarray  # (10,) clock time of each motor reply the observation used
    imu_stamp: float  # of the IMU sample it used


@dataclass
class Command:
    time: float
    stage: str
    fields: tuple  # (p, v, kp, kd, t_ff), each (10,), joint space, before encoding


@dataclass(repr=False)  # its records are long
class Run:
    exit_code: int
    stop_reason: str
    robot: object
    policy: object
    motors: list
    record: HilRecord
    steps: list[PolicyStep] = field(default_factory=list)
    commands: list[Command] = field(default_factory=list)
    _sent: dict = field(default_factory=dict)  # (time, joint) -> physics step

    def reply_step(self, stamp: float, joint: int) -> int:
        """The physics step whose state the reply read at ``stamp`` reported (lock-step:
        the bus reads a reply at the simulated time the motor sent it)."""
        if len(self._sent) != len(self.record.replies):
            self._sent = {(t, j): s for t, j, s in self.record.replies}
        return self._sent[(stamp, joint)]


class _Recording:
    """The policy, recording what it was asked and answered (the loop's own path runs)."""

    def __init__(self, policy, on_act):
        self._policy, self._on_act = policy, on_act

    def __getattr__(self, name):
        return getattr(self._policy, name)

    def act(self, obs):
        action = self._policy.act(obs)
        self._on_act(obs, action)
        return action


def run_default(tmp_path, duration_s: float = DURATION_S) -> Run:
    settings = DeploySettings(hil=True, policy="default", course="hw4", phase_mode="auto",
                              duration_s=duration_s, log_path=tmp_path / "hil.jsonl")
    with open_deployment(settings) as dep:
        loop, bus = dep.loop, dep.bus
        dep.sim.record = HilRecord()
        run = Run(0, "", dep.robot, dep.policy, bus.motors, dep.sim.record)
        asked = {}

        def on_act(obs, action):
            if loop._stage == "policy":  # not the warm-up before the motors are live
                asked.update(obs=obs[0].numpy().copy(), action=action[0].numpy().copy())

        loop.policy = _Recording(dep.policy, on_act)
        policy_targets = loop._policy_targets

        def recorded_targets(states, imu):
            previous = loop.q_target.copy()
            target = policy_targets(states, imu)
            run.steps.append(PolicyStep(loop.clock.now(), asked.pop("obs"), asked.pop("action"),
                                        previous, target.copy(), states.stamp.copy(),
                                        imu.stamp))
            return target

        loop._policy_targets = recorded_targets
        command = bus.command

        def recorded_command(q, qd, kp, kd, tau, **kw):
            run.commands.append(Command(loop.clock.now(), loop._stage,
                                        tuple(np.array(a, dtype=float) for a in
                                              (q, qd, kp, kd, tau))))
            return command(q, qd, kp, kd, tau, **kw)

        bus.command = recorded_command
        run.exit_code = dep.run()
        run.stop_reason = loop.stop_reason
    return run


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return run_default(tmp_path_factory.mktemp("parity"))


def expected_phase(k: int) -> int:
    """``--phase auto`` from the right hand (1), flipped every 2.5 s of policy control."""
    return 1 - (k // int(2.5 * POLICY_HZ)) % 2


def true_observation(state_imu, state_joints, phase) -> np.ndarray:
    """The task's actor observation of the true state (float32, as the env builds it)."""
    f = lambda a: torch.as_tensor(np.asarray(a), dtype=torch.float32)[None]  # noqa: E731
    ang_vel, gravity = imu_signals(f(state_imu.base_quat), f(state_imu.base_ang_vel))
    return actor_observation(ang_vel, gravity, f(state_joints.q), f(state_joints.qd),
                             torch.tensor([float(phase)]))[0].numpy()


def codec_steps(motors, name: str) -> np.ndarray:
    """(10,) one code of field ``name`` per joint, from each motor's MIT ranges."""
    def one(r):
        return {"p": step(-r.p_max, r.p_max, P_BITS), "v": step(-r.v_max, r.v_max, V_BITS),
                "kp": step(0.0, r.kp_max, KP_BITS), "kd": step(0.0, r.kd_max, KD_BITS),
                "t": step(-r.t_max, r.t_max, T_BITS)}[name]
    return np.array([one(m.ranges) for m in sorted(motors, key=lambda m: m.index)])


def test_the_run_is_a_whole_policy_run_through_the_three_phases(run):
    assert run.exit_code == 0, run.stop_reason
    assert len(run.steps) == int(DURATION_S * POLICY_HZ)
    phases = [int(s.obs[-1]) for s in run.steps]
    assert [p for k, p in enumerate(phases) if k == 0 or p != phases[k - 1]] == [1, 0, 1]
    # the actor sees no history: its 27 numbers are the five terms of one instant
    assert [n for n, _ in ACTOR_LAYOUT] == ["base_ang_vel", "projected_gravity", "q", "qd",
                                            "phase"]
    assert ACTOR_DIM == 27


def test_each_observation_is_the_true_state_it_measured_within_the_codec(run):
    """Every field against the simulator's true state at the instant it was measured:
    the IMU's sample for the torso rate and gravity, each motor's reply for its q, q-dot."""
    states = run.record.states
    tol = np.zeros(ACTOR_DIM)
    tol[FIELDS["q"]] = codec_steps(run.motors, "p")
    tol[FIELDS["qd"]] = codec_steps(run.motors, "v")
    worst = np.zeros(ACTOR_DIM)
    for k, s in enumerate(run.steps):
        imu = states[run.record.imu[s.imu_stamp]]
        joint_steps = {run.reply_step(s.reply_stamps[j], j) for j in range(10)}
        assert len(joint_steps) == 1, f"policy step {k}: replies from physics steps {joint_steps}"
        joints = states[joint_steps.pop()]
        expected = true_observation(imu, joints, expected_phase(k))
        diff = np.abs(s.obs - expected)
        bound = tol + f32_tolerance(expected)
        bad = np.nonzero(diff > bound)[0]
        assert not len(bad), (f"policy step {k}: observation[{bad[0]}] {s.obs[bad[0]]:.6f}, "
                              f"the true state's {expected[bad[0]]:.6f} (tolerance "
                              f"{bound[bad[0]]:.2e})")
        worst = np.maximum(worst, diff)
    print("largest |deploy - true| per field:",
          {name: float(worst[sl].max()) for name, sl in FIELDS.items()})


def test_the_imu_and_the_encoders_are_read_at_one_instant(run):
    """Training pairs the torso rate and gravity with q and q-dot of the same instant."""
    states = run.record.states
    skew, worst = set(), np.zeros(6)
    for k, s in enumerate(run.steps):
        joint_step = run.reply_step(s.reply_stamps[0], 0)
        skew.add(run.record.imu[s.imu_stamp] - joint_step)
        one_instant = states[joint_step]
        expected = true_observation(one_instant, one_instant, expected_phase(k))
        worst = np.maximum(worst, np.abs(s.obs[:6] - expected[:6]))
    assert skew == {0}, (f"the IMU sample is {sorted(skew)} physics steps newer than the "
                         f"encoders; torso rate off by up to {worst[:3].max():.2f} rad/s, "
                         f"gravity by up to {worst[3:].max():.3f}")
    assert (worst <= 1e-5).all()


@pytest.fixture(scope="module")
def task_env(run, robot):
    """Eval's env of the policy (its training's task, noise off): its ``step`` is the
    task's own path from an action to the joint targets."""
    from brachia_cli.evaluation.evaluate import make_eval_env

    env = make_eval_env(run.policy, robot, resolve_course("hw4"), "mujoco", episodes=1,
                        seconds=DURATION_S + 5, seed=0, randomize=False)
    yield env
    env.engine.close()


def test_each_action_becomes_the_target_training_computes(run, task_env):
    """Scale, default-pose offset, clip of the action, clip to the joint limits and the
    bound on each target's step: the env's ``step`` from the same previous target."""
    r, pol = run.robot, run.policy
    worst = 0.0
    moved = dict.fromkeys(("action clip", "joint limits", "step bound"), 0)
    for k, s in enumerate(run.steps):
        task_env.q_target = torch.as_tensor(s.previous, dtype=torch.float32)[None]
        task_env.step(torch.as_tensor(s.action)[None])
        expected = task_env.q_target[0].double().numpy()
        diff = np.abs(s.target - expected)
        assert (diff <= f32_tolerance(expected)).all(), (
            f"policy step {k}: deploy's targets {s.target.round(5)}, the task's "
            f"{expected.round(5)}")
        worst = max(worst, float(diff.max()))
        scaled = r.default_pose + pol.action_scale * np.clip(s.action, -pol.action_clip,
                                                             pol.action_clip)
        inside = np.clip(scaled, r.lower, r.upper)
        moved["action clip"] += int((np.abs(s.action) > pol.action_clip).any())
        moved["joint limits"] += int((inside != scaled).any())
        moved["step bound"] += int((np.abs(inside - s.target) > 1e-9).any())
    print(f"largest |deploy - task| target: {worst:.2e} rad; policy steps (of "
          f"{len(run.steps)}) in which each limit moved a target: {moved}")
    # the run goes through every limit on the way, not only the scaling
    assert all(moved.values()), moved


def test_each_command_carries_the_target_and_the_gains_training_uses(run, task_env):
    """Under the policy every motor cycle commands the last policy target with the gains
    the policy trained with, v = 0 and no feed-forward torque (training's PD: kp (q* - q)
    - kd q-dot); as decoded by the motors, within one code of each field."""
    kp, kd = task_env.engine.kp[0], task_env.engine.kd[0]
    np.testing.assert_array_equal(kp, run.robot.kp)
    policy_times = [s.time for s in run.steps]
    targets = [s.target for s in run.steps]
    decoded = {}
    for t, j, fields in run.record.commands:
        decoded.setdefault(t, {})[j] = fields
    steps = {name: codec_steps(run.motors, name) for name in ("p", "v", "kp", "kd", "t")}
    worst = dict.fromkeys(steps, 0.0)
    n = early = 0
    for c in run.commands:
        if c.stage != "policy":
            continue
        k = int(np.searchsorted(policy_times, c.time, side="right")) - 1
        if k < 0:  # the soft start's last target, until the first cycle the policy runs in
            early += 1
            continue
        p, v, kp_c, kd_c, t_ff = c.fields
        np.testing.assert_array_equal(p, targets[k])
        np.testing.assert_array_equal(v, 0.0)
        np.testing.assert_array_equal(t_ff, 0.0)
        np.testing.assert_array_equal(kp_c, kp)
        np.testing.assert_array_equal(kd_c, kd)
        got = np.array([decoded[c.time][j] for j in range(10)]).T  # (5, 10)
        for name, sent, back in zip(steps, c.fields, got, strict=True):
            diff = np.abs(back - sent)
            assert (diff <= steps[name] + 1e-9).all(), (
                f"t {c.time:.3f}: field {name} decoded {back.round(5)}, sent {sent.round(5)}")
            worst[name] = max(worst[name], float(diff.max()))
        n += 1
    assert early < 4  # the policy runs every fourth cycle of the loop's count
    assert n + early == int(DURATION_S * 200)
    print("largest |decoded - sent| per command field:", worst)


def test_each_motor_applies_the_torque_of_trainings_pd_within_the_codec(run):
    """The torque the HIL's motors applied over each physics step under the policy, from
    the command they decoded, against training's PD law (``pd_torque``) on the command
    deploy sent, at the state the step started from: within what one code of p, v, kp,
    kd and t can change it."""
    from brachia_cli.engines.base import pd_torque

    r = run.robot
    steps = {name: codec_steps(run.motors, name) for name in ("p", "v", "kp", "kd", "t")}
    sent = [(c.time, c.fields) for c in run.commands if c.stage == "policy"]
    times = [t for t, _ in sent]
    states = run.record.states
    worst, n = 0.0, 0
    for k in sorted(states):
        state, before = states[k], states.get(k - 1)
        i = int(np.searchsorted(times, state.time, side="right")) - 1
        if before is None or i < 0 or state.time > run.steps[-1].time:
            continue  # not yet (or no longer) under the policy's commands
        p, _, kp, kd, _ = sent[i][1]
        expected = pd_torque(r, p, before.q, before.qd, kp, kd)
        bound = (kp * steps["p"] + steps["kp"] * np.abs(p - before.q) + kd * steps["v"]
                 + steps["kd"] * np.abs(before.qd) + steps["t"] + 1e-9)
        diff = np.abs(state.tau - expected)
        assert (diff <= bound).all(), (f"physics step {k}: the motors applied "
                                       f"{state.tau.round(3)}, training's PD "
                                       f"{expected.round(3)}")
        worst, n = max(worst, float(diff.max())), n + 1
    assert n >= DURATION_S * 200 - 8
    print(f"largest |applied - training's PD| torque: {worst:.4f} N m over {n} steps")
