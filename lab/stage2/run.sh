#!/usr/bin/env bash
# Stage 2 screening: a fine-tune of the shipped default (its optimiser continued) with the
# default recipe's stage-8 settings (task_stop, 2e-4 fixed, noise cap 0.1, no entropy, the
# motors' line and a 1-step delay), stage 2's weights from the first iteration.
#   REWARDS  reward file (default: Table III, brachia_cli/task/configs/wgrl.yaml)
#   RUN      run name under lab/runs;  ITERS (500);  SEED (0)
set -euo pipefail
cd "$(dirname "$0")/../.."
R=brachia_cli/train/recipes
brachia train --engine mujoco --num-envs 256 --seed "${SEED:-0}" \
  --reward-config "${REWARDS:-brachia_cli/task/configs/wgrl.yaml}" \
  --task-config $R/default/task_stop.yaml \
  --stage1-iterations 0 --iterations "${ITERS:-500}" \
  --learning-rate 0.0002 --lr-schedule fixed --init-std 0.1 --entropy-coef 0 \
  --init-from policies/default --init-optimizer \
  --runs-dir lab/runs --run-name "$RUN" --save-interval 100 "$@"
