#!/usr/bin/env bash
# Byte-for-byte comparison of two flashcov binaries' outputs, for refactors that must change
# nothing: every output file but run.json and the folder's bookkeeping (.flashcov/), and
# run.json but its timings, threads, version and command, on the bundled scenes and the
# benchmark cities.
#   tests/regression/compare_outputs.sh OLD_BINARY NEW_BINARY [--large]
# Scenes: Delft, Linz district, VU8 box (each with --per-point and --gradient), paper_sim
# optimize (gradient; with the normalized and line_search step rules; with stale visibility
# and an early stop), a greedy optimize over a candidate grid on Delft, depth of the VU8, and
# city200k optimize (4 s); with --large also the 1 M and 10 M cities' per-point CSVs (hashed)
# and ray counts. Needs the benchmark meshes (data/bench/make.sh) for city200k and --large.
# Exit 0 when everything is identical; prints each difference otherwise.
set -uo pipefail
old=$(realpath "$1"); new=$(realpath "$2"); large=${3:-}
repo=$(cd "$(dirname "$0")/../.." && pwd)
cd "$repo"
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
status=0

run_both() {  # name, then the command line after the binary (OUT stands for the output folder)
  local name=$1; shift
  for side in old new; do
    local bin=$old; [ $side = new ] && bin=$new
    local out="$work/$side/$name"
    mkdir -p "$out"
    local args=("${@//OUT/$out}")
    FLASHCOV_NO_REEXEC=1 "$bin" "${args[@]}" --quiet >"$out.stdout" 2>"$out.stderr" || {
      echo "$name: $side exited $? ($(head -c 200 "$out.stderr"))"; status=1; }
  done
  local files
  files=$( (cd "$work/old/$name" && find . -type f ! -path './.flashcov/*' ! -name run.json; \
            cd "$work/new/$name" && find . -type f ! -path './.flashcov/*' ! -name run.json) | sort -u)
  local n=0
  for f in $files; do
    n=$((n + 1))
    if ! cmp -s "$work/old/$name/$f" "$work/new/$name/$f"; then echo "$name: $f differs"; status=1; fi
  done
  # run.json: everything but what varies with a run (timings, threads, the command's paths).
  if [ -f "$work/old/$name/run.json" ] && ! python3 - "$work/old/$name/run.json" "$work/new/$name/run.json" <<'PY'
import json, sys
def load(p):
    d = json.load(open(p))
    for k in ("timings_s", "threads", "command", "version"):
        d.pop(k, None)
    return d
sys.exit(0 if load(sys.argv[1]) == load(sys.argv[2]) else 1)
PY
  then echo "$name: run.json (resolved scene) differs"; status=1; fi
  echo "$name: $n files compared"
}

# Greedy candidates on a grid over the Delft block (the scene's own sensors are dropped).
sed -e 's#\.\./meshes/#'"$repo"'/data/meshes/#' data/scenes/delft.yaml > "$work/delft_greedy.yaml"
cat >>"$work/delft_greedy.yaml" <<'YAML'
optimize:
  candidate_grid:
    model: wide120
    box: {min: [84850, 447480, 8], max: [85050, 447600, 8]}
    step: [50, 40, 0]
    rotations_deg: [[180, 0, 0], [235, 0, 0], [235, 0, 90]]
  max_sensors: 6
YAML

run_both delft evaluate data/scenes/delft.yaml --out OUT --per-point OUT/points.csv --gradient
run_both linz evaluate data/scenes/linz_district.yaml --out OUT --per-point OUT/points.csv --gradient
run_both vu8 evaluate data/scenes/vu8_box.yaml --out OUT --per-point OUT/points.csv --gradient
run_both vu8_depth depth data/scenes/vu8_box.yaml --sensor 0 --out OUT
run_both paper optimize data/scenes/paper_sim.yaml --out OUT
# The step rules, and a stale-visibility run that stops early (its last row made exact).
for rule in normalized line_search; do
  sed -e 's#\.\./meshes/#'"$repo"'/data/meshes/#' -e "s/^  dt: 0.1$/  dt: 0.1\n  step_rule: $rule/" \
    data/scenes/paper_sim.yaml > "$work/paper_$rule.yaml"
  run_both "paper_$rule" optimize "$work/paper_$rule.yaml" --out OUT --duration 5
done
sed -e 's#\.\./meshes/#'"$repo"'/data/meshes/#' \
  -e 's/^  dt: 0.1$/  dt: 0.1\n  visibility_refresh_steps: 3\n  stop: {window: 2, rel_tol: 0.5}/' \
  data/scenes/paper_sim.yaml > "$work/paper_stale_stop.yaml"
run_both paper_stale_stop optimize "$work/paper_stale_stop.yaml" --out OUT
run_both greedy optimize "$work/delft_greedy.yaml" --out OUT --method greedy
if [ -f out/bench/city200k.ply ]; then
  run_both city200k optimize data/bench/city200k.yaml --out OUT --duration 4
else
  echo "city200k: skipped (run data/bench/make.sh first)"
fi
if [ "$large" = --large ]; then
  for city in city1m city10m; do
    if [ ! -f out/bench/$city.ply ]; then echo "$city: skipped (data/bench/make.sh)"; continue; fi
    for side in old new; do
      bin=$old; [ $side = new ] && bin=$new
      mkdir -p "$work/$side"
      FLASHCOV_NO_REEXEC=1 "$bin" evaluate data/bench/$city.yaml --out "$work/$side/$city" \
        --per-point "$work/$side/$city.csv" --quiet >/dev/null 2>&1 || { echo "$city: $side failed"; status=1; }
      sha256sum <"$work/$side/$city.csv" | cut -c1-64 >"$work/$side/$city.hash"
      grep -o '"rays_cast": [0-9]*' "$work/$side/$city/report.json" >>"$work/$side/$city.hash"
      rm -rf "$work/$side/$city" "$work/$side/$city.csv"
    done
    if cmp -s "$work/old/$city.hash" "$work/new/$city.hash"; then
      echo "$city: per-point hash and rays identical ($(tr '\n' ' ' <"$work/new/$city.hash"))"
    else
      echo "$city: differs"; status=1
    fi
  done
fi
[ $status -eq 0 ] && echo "identical" || echo "DIFFERENCES FOUND"
exit $status
