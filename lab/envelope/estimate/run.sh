#!/usr/bin/env bash
# The envelope with support_lost on the IMU-and-encoder hook-height estimate (as deploy
# applies it), on the same trials as lab/envelope/README.md. Run from the repo root.
set -euo pipefail
out=lab/envelope/estimate
for k in 0 1 2 3; do
  brachia eval --course flat400 --seconds 60 --episodes 30 --seed $k \
      --json $out/eval_flat400_60s_30ep_seed$k.json
done
for k in 4 5; do brachia eval --course flat400 --seconds 60 --episodes 30 --seed $k \
      --json $out/falls/eval_flat400_60s_30ep_seed$k.json; done
for k in 0 2 4 5; do brachia eval --course lab/long17/incline/incline10.yaml --seconds 60 \
      --episodes 30 --seed $k --json $out/falls/eval_incline10_60s_30ep_seed$k.json; done
