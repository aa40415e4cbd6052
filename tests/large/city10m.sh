#!/usr/bin/env bash
# Large-input check, outside the unit suite (issue #7): generates the 10 M-triangle gencity
# scene with 64 sensors, evaluates it, and reports wall time and peak memory, to show that a
# city-scale run fits well inside a 24 GiB machine. Usage (from the repository):
#   bash tests/large/city10m.sh [build/apps/flashcov]
# Writes to out/large/ (ignored by git). Exit status 1 when the evaluation fails or its peak
# RSS exceeds a quarter of 24 GiB; it also says whether issue #6's 200 bytes per triangle hold.
set -euo pipefail
cd "$(dirname "$0")/../.."
flashcov=${1:-build/apps/flashcov}
mkdir -p out/large
"$flashcov" gencity --triangles 10000000 --seed 1 --sensor-count 64 --quiet \
  --out out/large/city10m.ply --scene out/large/city10m.yaml
# Images off the critical path: a coarse heatmap keeps the run about the evaluation.
printf 'output:\n  heatmap: {resolution: 8}\n' >> out/large/city10m.yaml
/usr/bin/time -f '%e %M' -o out/large/time.txt \
  "$flashcov" evaluate out/large/city10m.yaml --out out/large/eval --quiet
read -r wall kb < out/large/time.txt
triangles=$(python3 -c "import json; print(json.load(open('out/large/eval/report.json'))['task_points'])")
python3 - "$wall" "$kb" "$triangles" <<'PY'
import sys
wall, kb, tri = float(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
rss = kb * 1024
print(f"10 M gencity, 64 sensors: wall {wall:.1f} s, peak RSS {rss / 2**30:.2f} GiB "
      f"({rss / tri:.0f} bytes per triangle, {100 * rss / (24 * 2**30):.1f} % of 24 GiB)")
print(f"issue #6 budget of 200 bytes per triangle: {'met' if rss <= 200 * tri else 'NOT met'}")
sys.exit(0 if rss <= 6 * 2**30 else 1)
PY
