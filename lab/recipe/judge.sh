#!/usr/bin/env bash
# The rule that judges each from-scratch seed of the default recipe (lab/README.md, fixed
# before the runs finish), on one run's stage-8 best.pt. Run from the repository root:
#   bash lab/recipe/judge.sh runs/recipe-default-s0          -> lab/recipe/<run>/...
#   python3 lab/recipe/judge.py lab/recipe/recipe-default-s*  (the verdicts, side by side)
# 1. flat400 in MuJoCo, 4 eval seeds x 30 trials x 60 s, the motors as trained;
# 2. flat400 in PyBullet, 10 trials x 60 s, the motors as trained;
# 3. hw4 in the HIL, --phase auto, 7.5 s, with the motor model and the CAN wire timed.
set -euo pipefail
run=${1%/}
name=$(basename "$run")
ckpt=${CHECKPOINT:-$run/checkpoints/best.pt}
out=lab/recipe/$name
mkdir -p "$out"
[ -f "$ckpt" ] || { echo "judge: $ckpt: no such checkpoint" >&2; exit 2; }
for seed in 0 1 2 3; do
  brachia eval --policy "$ckpt" --course flat400 --episodes 30 --seconds 60 --seed "$seed" \
    --motor-model --command-delay 1 --json "$out/flat400_mujoco_s$seed.json" > /dev/null
done
brachia eval --policy "$ckpt" --engine pybullet --course flat400 --episodes 10 --seconds 60 \
  --motor-model --command-delay 1 --json "$out/flat400_pybullet.json" > /dev/null
brachia deploy --hil --course hw4 --policy "$ckpt" --yes --phase auto --duration 7.5 \
  --hil-motor-model --hil-can-wire --log "$out/hil_hw4.jsonl" | tail -n 4 > "$out/hil_hw4.txt" || true
gzip -f "$out/hil_hw4.jsonl"
echo "judged $name ($ckpt): $out"
