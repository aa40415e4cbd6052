#!/bin/sh
# Regenerates the benchmark scenes (see README.md here): the meshes go to
# out/bench/ (ignored by git, hundreds of MB); the scene files in this folder are rewritten,
# byte for byte the same (gencity is deterministic). Then prints the bench commands.
#   data/bench/make.sh            (from anywhere; FLASHCOV=path/to/flashcov to override)
set -eu
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
flashcov=${FLASHCOV:-$repo/build/apps/flashcov}
linz=../shared/data/linz_center_lod2/linz_center_lod2.obj  # relative to the repository

cd "$repo"
mkdir -p out/bench
"$flashcov" gencity --triangles 1000000 --seed 1 --sensor-count 7 \
  --out out/bench/city1m.ply --scene data/bench/city1m.yaml
"$flashcov" gencity --triangles 10000000 --seed 1 --sensor-count 64 \
  --out out/bench/city10m.ply --scene data/bench/city10m.yaml
"$flashcov" gencity --triangles 200000 --seed 2 --sensor-count 7 \
  --out out/bench/city200k.ply --scene data/bench/city200k.yaml
if [ -f "$linz" ]; then
  "$flashcov" gencity --ground-for "$linz" --seed 1 --sensor-count 64 \
    --out out/bench/linz_ground.ply --scene data/bench/linz.yaml
else
  echo "linz: skipped: data absent ($linz)"
fi
# linz_fine.yaml: linz.yaml with its task points of at most 4 m (max_edge: 4), the scene of
# the whole job at city scale; written from the committed linz.yaml, with or without the OBJ.
{
  echo "# linz.yaml with scene.max_edge: 4 (task points of at most 4 m); written by data/bench/make.sh."
  sed '/^scene:$/a\
  max_edge: 4' data/bench/linz.yaml
} > data/bench/linz_fine.yaml

echo "benchmarks (from $repo):"
echo "  $flashcov bench data/bench/city1m.yaml --json out/bench/city1m.json"
echo "  $flashcov bench data/bench/city10m.yaml --json out/bench/city10m.json"
echo "  $flashcov bench data/bench/linz.yaml --skip-missing --json out/bench/linz.json"
echo "  $flashcov bench data/bench/linz_fine.yaml --skip-missing --repeat 1 \\"
echo "      --outputs report,heatmap,sensor_maps,coverage_ply,sensors_ply --json out/bench/linz_fine.json"
echo "optimizer step (run.json timings_s.evaluate / 40, or bench's optimizer_step_s):"
echo "  $flashcov optimize data/bench/city200k.yaml --out out/bench/opt200k --duration 4"
echo "  $flashcov bench data/bench/city200k.yaml --optimizer-steps 40"
