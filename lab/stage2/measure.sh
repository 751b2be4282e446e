#!/usr/bin/env bash
# One policy on flat400, 4 seeds x 30 trials x 60 s, with the motors' line and a 1-step
# command delay (the default recipe's training conditions): bars, e - e_ref, the 200 Hz
# joint speeds and the torso's tilt (brachia eval's report). Usage:
#   bash lab/stage2/measure.sh POLICY TAG [SEED...]    -> lab/stage2/eval/TAG_sSEED.json
set -euo pipefail
policy=$1 tag=$2; shift 2
seeds=("$@"); [ ${#seeds[@]} -gt 0 ] || seeds=(0 1 2 3)
out=lab/stage2/eval
mkdir -p "$out"
for seed in "${seeds[@]}"; do
  brachia eval --policy "$policy" --runs-dir lab/runs --course flat400 --episodes 30 \
    --seconds 60 --seed "$seed" --motor-model --command-delay 1 --threads "${THREADS:-0}" \
    --json "$out/${tag}_s${seed}.json" > /dev/null
  echo "done $tag seed $seed"
done
