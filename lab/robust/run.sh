#!/usr/bin/env bash
# A pilot of the robust stage: a fine-tune of the shipped default (its optimiser
# continued) with the default recipe's stage-8 settings (2e-4 fixed, noise cap 0.1, no
# entropy, stage 2's weights: default/rewards_refine.yaml) on TASK (default:
# lab/robust/task_curriculum.yaml).
#   RUN  run name under runs/;  ITERS (500);  SEED (0); extra options after
set -euo pipefail
cd "$(dirname "$0")/../.."
R=brachia_cli/train/recipes
brachia train --engine mujoco --num-envs 256 --seed "${SEED:-0}" \
  --reward-config $R/default/rewards_refine.yaml --stage1-iterations 0 \
  --task-config "${TASK:-lab/robust/task_curriculum.yaml}" --iterations "${ITERS:-500}" \
  --learning-rate 0.0002 --lr-schedule fixed --init-std 0.1 --entropy-coef 0 \
  --init-from policies/default --init-optimizer \
  --runs-dir runs --run-name "$RUN" --save-interval 100 --threads 1 "$@"
