#!/usr/bin/env bash
# One checkpoint on the robust stage's pilot courses, MuJoCo, 30 trials x 60 s from the
# hardware start, eval seed 0, the motors as stage 8 trains them (the line, a 1-step
# delay): flat400 (the start kept?), circular36 and incline5 (never trained on). With
# PYBULLET=1, also flat400 in PyBullet, 10 trials x 60 s (the recipe judge's).
#   bash lab/robust/measure.sh CHECKPOINT NAME   -> lab/robust/eval/NAME_<course>.json
set -euo pipefail
cd "$(dirname "$0")/../.."
mkdir -p lab/robust/eval
for course in flat400 circular36 incline5; do
  brachia eval --policy "$1" --course "$course" --episodes 30 --seconds 60 --seed 0 \
    --motor-model --command-delay 1 --json "lab/robust/eval/$2_$course.json" > /dev/null
done
if [ "${PYBULLET:-0}" = 1 ]; then
  brachia eval --policy "$1" --engine pybullet --course flat400 --episodes 10 --seconds 60 \
    --seed 0 --motor-model --command-delay 1 --json "lab/robust/eval/$2_flat400-pybullet.json" \
    > /dev/null
fi
