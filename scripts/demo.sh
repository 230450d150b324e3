#!/usr/bin/env bash
# The main job until the supervisor exists: render a simulated row, detect the central row,
# end of row and turning direction on it (and on real CRDLD frames when ../shared is there),
# and compare with the ground truth.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh serve
. .venv/bin/activate
out=${1:-runs/demo}
mkdir -p "$out"
rownav sim render --field paper-sugar-beet --seed 1 --frames 150 --fps 10 --out "$out/sim"
rownav detect "$out"/sim/rgb_*.png --out "$out/sim_detect.csv" --overlays "$out/sim_overlays"
python scripts/sim_accuracy.py "$out/sim" "$out/sim_detect.csv"
if [ -d ../shared/data/crdld-rgbd/test/image ]; then
  rownav detect ../shared/data/crdld-rgbd/test/image --out "$out/crdld_test_detect.csv"
  echo "real CRDLD test frames: $out/crdld_test_detect.csv"
fi
