# How the shipped default (policies/default) was made, as one recipe from scratch. It was
# made by seven brachia train runs, each started (--init-from) from a checkpoint of the one
# before (lab/README.md, "The shipped default's lineage"; docs/training.md): stages 1 to 7
# are those runs, with the iterations each one gave the next. Stage 8 is the paper's
# stage 2 (9 000 iterations: the second column of stages 4-7's reward file, the energy
# term's scale at 30 J), which the shipped default never trained: its every metrics line
# is stage 1.
#
# What differs from the seven runs:
# - Runs 1 and 2 were stopped by hand at 849 and 2649; here they are counts (850, 2 650).
# - The runs used seeds 0, 0, 3, 0, 0, 1 and 3; a recipe runs on the one --seed.
# - Stages 1-7 train with the runs' motors: no torque-speed line, no command delay (the
#   runs predate both). From scratch with both on, seeds 0 and 1 never learned w4-w5 in
#   stage 1 and made no bar by iteration 1 840 (lab/motors_scratch/README.md). Stage 8
#   trains with them (default/task_refine.yaml), as the stage-2 candidates were measured:
#   fine-tunes of the shipped default with the motors on (lab/stage2/README.md). The
#   shipped default, evaluated with both, gave 19.28 bars per 60 s flat400 trial against
#   24.93 without (policies/default/README.md).
# - Stage 8 is new. It trains the second column of stages 4-7's reward file with the
#   energy term's scale at 30 J (default/rewards_refine.yaml). Chosen by
#   fine-tuning the shipped default for 300 iterations each way with the motors' line
#   and the delay on, and evaluating on flat400 (4 x 30 x 60 s; lab/stage2/README.md,
#   2026-12-24): Table III's second column as printed (wgrl.yaml) lost the hardware
#   start (1.00 bars per trial at iteration 260), as did that column with scale 30 and
#   the support hook's speed only (1.73), and the file's second column at scale 10
#   (wgrl17-stage2-s3: 1.79). At scale 30 the file's second column gave 22.57 +- 1.11
#   bars and 7 falls in 120, against the default's 19.28 +- 1.29 and 29 under the same
#   conditions.
#
# Departures from the paper are marked "paper:" beside the value, here and in the stage
# files (default/*.yaml). The paper's PPO is brachia's default: learning rate 1e-3 with
# the adaptive schedule, entropy 0.01, initial action noise std 1.0.
format: brachia-recipe
version: 1
description: >-
  The shipped default's seven runs as stages from scratch (11 266 iterations), with their
  ideal motors, then the paper's stage 2 (9 000) with the motor model: stages 4-7's
  reward file, its energy term at 30 J.
defaults:
  engine: mujoco         # paper: Isaac Gym; the seven runs' engine
  num_envs: 256          # paper: 4096; the seven runs'
stages:
  # run 1, wgrl14-scratch-s0
  - name: scratch
    task: default/task_short.yaml           # paper: 20 s episodes, thresholds from 0.03
    rewards: default/rewards_seat.yaml      # paper: Table III (wgrl.yaml); four terms differ
    reward_stage: 1
    iterations: 850                          # paper: 4000 in stage 1
  # run 2, wgrl14-ft-s0: a fine-tune with a fresh optimiser
  - name: noise-cap
    task: default/task_short.yaml
    rewards: default/rewards_seat.yaml
    reward_stage: 1
    iterations: 2650
    init_std: 0.1                            # paper: no cap on the noise std
    entropy_coef: 0.0                        # paper: 0.01
    carry: [networks, normalizers, curriculum]  # paper: one run, the optimiser too
  # run 3, wgrl15-swap-s3: the optimiser continued (--init-optimizer)
  - name: swap
    task: default/task_swap.yaml            # 20 s episodes, the hands' swap on a lost support
    rewards: default/rewards_seat.yaml
    reward_stage: 1
    iterations: 1700
    init_std: 0.1                            # paper: no cap
    entropy_coef: 0.0                        # paper: 0.01
    carry: [networks, normalizers, optimizer, curriculum]
  # run 4, wgrl15-vel5lr-s0
  - name: speed-penalty
    task: default/task_swap.yaml
    rewards: default/rewards_seat_vel5.yaml  # paper: joint speed penalty -0.01, -0.05
    reward_stage: 1
    iterations: 2500
    learning_rate: 0.0001                    # paper: 1e-3, adaptive
    lr_schedule: fixed                       # paper: adaptive
    init_std: 0.1                            # paper: no cap
    entropy_coef: 0.0                        # paper: 0.01
    carry: [networks, normalizers, optimizer, curriculum]
  # run 5, wgrl16-bound05-s0
  - name: target-bound
    task: default/task_bound.yaml           # paper: no bound on the target's step
    rewards: default/rewards_seat_vel5.yaml
    reward_stage: 1
    iterations: 1066
    learning_rate: 0.0001                    # paper: 1e-3, adaptive
    lr_schedule: fixed                       # paper: adaptive
    init_std: 0.1                            # paper: no cap
    entropy_coef: 0.0                        # paper: 0.01
    carry: [networks, normalizers, optimizer, curriculum]
  # run 6, wgrl17-lr2e4-s1
  - name: rate-2e-4
    task: default/task_bound.yaml
    rewards: default/rewards_seat_vel5.yaml
    reward_stage: 1
    iterations: 1000
    learning_rate: 0.0002                    # paper: 1e-3, adaptive
    lr_schedule: fixed                       # paper: adaptive
    init_std: 0.1                            # paper: no cap
    entropy_coef: 0.0                        # paper: 0.01
    carry: [networks, normalizers, optimizer, curriculum]
  # run 7, wgrl17-stop-s3: the shipped default is this stage's last iteration (1499)
  - name: speed-stop
    task: default/task_stop.yaml            # paper: no speed stop, speeds at 50 Hz
    rewards: default/rewards_seat_vel5.yaml
    reward_stage: 1
    iterations: 1500
    learning_rate: 0.0002                    # paper: 1e-3, adaptive
    lr_schedule: fixed                       # paper: adaptive
    init_std: 0.1                            # paper: no cap
    entropy_coef: 0.0                        # paper: 0.01
    carry: [networks, normalizers, optimizer, curriculum]
  # the paper's stage 2 (9 000 iterations): stages 4-7's second column, energy at 30 J
  - name: refine
    task: default/task_refine.yaml          # stage 7's, the motors on; paper: the task defaults
    rewards: default/rewards_refine.yaml     # paper: Table III's second column (wgrl.yaml); see above
    reward_stage: 2
    iterations: 9000
    learning_rate: 0.0002                    # paper: stage 2 goes on with stage 1's PPO
    lr_schedule: fixed                       # paper: adaptive
    init_std: 0.1                            # paper: no cap
    entropy_coef: 0.0                        # paper: 0.01
    carry: [networks, normalizers, optimizer, curriculum]
    # paper: the last checkpoint. Stage 2's checkpoints swing between keeping the start and
    # hanging (lab/stage2/README.md: 22.57, 6.88, 22.25 and 19.81 bars per trial at 299,
    # 499, 699 and 999), and in PyBullet those at 699 and 999 hang (9.9 and 11.5 against
    # the default's 21.8): keep the best by the hardware start, 10 x 60 s every 250, in
    # both engines, the worse one's bars counting.
    keep_best: {every: 250, episodes: 10, seconds: 60, engines: [mujoco, pybullet]}
