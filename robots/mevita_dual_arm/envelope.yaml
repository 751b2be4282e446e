# The safety envelope of mevita_dual_arm: the rules deploy stops on, eval reports and
# training may end episodes on (brachia_cli/envelope.py reads this file). Each rule reads
# only what the robot has: the torso IMU and the motor encoders. support_lost reads the
# hooks' heights as the robot estimates them (HookHeightEstimate: the accelerometer
# integrated, pulled towards the kinematics of the hook that holds; forward kinematics
# for the hooks above the torso), in eval and in deploy alike. The measurements named
# below are in lab/envelope/ (README.md there and in estimate/: dates, commands, figures).
format: brachia-envelope
version: 1
rules:
  support_lost:
    threshold: 0.10         # both hooks lower than window_s ago by more than this
    window_s: 0.10
    estimator_tau_s: 0.30   # the hook-height estimate's pull towards the support hook
    unit: m
    source: >-
      the distribution of successful simulated trials with a 23 % margin: over any 0.1 s,
      the hook that dropped least dropped at most 0.081 m in 117 good flat400 trials
      (seeds 0-3; median of the trials' largest 0.043 m); every one of 6 simulated falls
      (flat400 seed 2, incline10 seeds 0 and 2) passes 0.10 m 0.12-0.22 s before it ends,
      the torso 0.70-1.04 m below its bar, and so do 6 more held out (0.12-0.36 s;
      lab/envelope/README.md). On the robot's estimate (tau 0.3 s: free fall's drop
      passes the threshold 0.15-0.18 s after a release; a bias of 0.2 m/s^2 drifts a hook
      0.006 m per window) the 12 falls are caught 0.10-0.36 s before they end and the
      non-falling trials stopped are the same 1 of 288; one good incline10 trial, whose
      true drop reaches 0.099 m, trips it (lab/envelope/estimate/README.md). In the HIL
      the default on hw4 reads at most 0.018 m, and a drop under it trips the rule 0.175
      s after the bars let go, the torso 0.171 m lower
    fault: loss of support (the support hook slipping off its bar, a missed catch)
  free_fall:
    threshold: 2.5          # the low-passed |specific force| below this
    window_s: 0.15          # first-order low-pass time constant
    unit: m/s^2
    source: >-
      physics: a body hanging or swinging on a bar reads the rope-like support's force
      (|f| near g or more); in free fall the accelerometer reads 0. From rest, the filtered
      reading crosses 2.5 m/s^2 0.15 ln(9.81/2.5) = 0.21 s after release, a 0.21 m drop.
      Checked on the distribution of successful simulated trials (117 good flat400 trials,
      seeds 0-3, lab/envelope/README.md): 0 of 117 cross it; the default's swing has
      flight phases down to ~2 m/s^2 for up to 0.2 s, so tighter settings stop good trials
      (tau 0.10 s at 2.5 m/s^2: 19 of 117). The simulated falls scrape the bars (3-6
      m/s^2) and do not cross it: support_lost catches them. Deploy applies it to the
      IMU's accelerometer (brachia_cli/deploy/safety.py FreeFallCheck, the same filter,
      started at g): in the HIL (docs/deploy.md) the bars let go with the default pose
      held and it fires 0.205 s later, the torso 0.21 m lower; the default policy on hw4
      (7.5 s) stays above 6.98 m/s^2. With the default policy's arms moving in the fall
      the torso reads a median 2.8 m/s^2 (5-95 %: 1.1-10.9), the filter bottoms at 3.19
      and the rule does not fire before the floor, 1.1 m down.
    fault: loss of support (both hooks off the bar, the robot dropping)
  angular_rate:
    threshold: 15.0
    unit: rad/s (|gyro|)
    source: >-
      the distribution of successful simulated trials with a 20 % margin: the largest
      |torso angular rate| in 117 good flat400 trials (seeds 0-3) is 12.3 rad/s
      (lab/envelope/README.md); 15 rad/s is above it by 22 %
    fault: a kick or spin the swing cannot make (a motor driven wild, a hit, a bad policy)
  joint_speed:
    threshold: 1.0
    unit: x the motor's speed limit (|q-dot| at every motor reply)
    source: >-
      motor datasheets as robot.yaml states them (actuators: AK70-10 24 rad/s, AK10-9
      26 rad/s, the usable limits also clipped in simulation); DeployConfig.velocity_ratio
      scales it in deploy's reply check
    fault: a motor faster than it is rated (runaway, lost load, a bad command)
  joint_position:
    threshold: 0.15
    unit: rad beyond the URDF joint limits
    source: >-
      the robot's geometry (robot.urdf joint limits); the margin covers the encoder's
      quantisation and overshoot at a limit; DeployConfig.position_margin in deploy
    fault: a joint past its range (collision with the robot's own body, encoder slip)
# The IMU's own ranges: a reading outside them, or not finite, is an IMU fault (WitMotion
# WT901 as brachia_cli/deploy/imu.py decodes it: +-2000 deg/s, +-16 g).
imu_range:
  gyro: 34.9               # rad/s, 2000 deg/s
  accel: 156.9             # m/s^2, 16 g
  quat_norm_error: 0.1     # |norm - 1|
