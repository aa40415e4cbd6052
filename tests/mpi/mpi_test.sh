#!/usr/bin/env bash
# flashcov under mpirun against the plain run (apps/README.md, "MPI"). Usage:
#   mpi_test.sh same FLASHCOV N SCENE [ARGS...]     evaluate: every output byte-identical
#   mpi_test.sh parts FLASHCOV N SCENE [--may-hold-all] [ARGS...]
#                                                   evaluate of the sums' outputs, the maps
#                                                   and the per-point CSV, each rank holding
#                                                   its part:
#                                                   byte-identical, and with N > 1 no rank
#                                                   holds the whole mesh (unless a small
#                                                   scene's halo may reach all of it)
#   mpi_test.sh optimize FLASHCOV N SCENE [ARGS...] optimize with its default outputs (from
#                                                   parts): every output byte-identical
#   mpi_test.sh optimize-parts FLASHCOV N SCENE [--may-hold-all] [ARGS...]
#                                                   optimize, each rank holding its part:
#                                                   every output byte-identical
#                                                   (trajectory.csv, greedy.csv, the plots,
#                                                   the maps, optimized.yaml), report.json but its count
#                                                   of rays (the caches' blockers come from each
#                                                   rank's BVH), and with N > 1 no rank holds
#                                                   the whole mesh
#   mpi_test.sh fail-mesh FLASHCOV SCENE [ARGS...]  rank 1 cannot read its mesh: every rank exits 2
#   mpi_test.sh fail-block FLASHCOV SCENE [ARGS...] rank 1 fails in its first block: every rank exits 1
#   mpi_test.sh fail-block-optimize FLASHCOV SCENE [ARGS...]   the same under optimize
#   mpi_test.sh fail-map FLASHCOV SCENE [ARGS...]   rank 1 fails colouring its second map (parts):
#                                                   every rank exits 1
#   mpi_test.sh fail-root-write-optimize FLASHCOV SCENE [ARGS...]
#                                                   optimize: rank 0 fails writing its first
#                                                   file (before.png with --outputs
#                                                   report,heatmap) while the others draw on:
#                                                   every rank exits 1
# run.json carries timings, so it is compared by its `mpi` object alone. Exits 77 (skipped)
# when mpirun is absent.
set -euo pipefail
command -v mpirun >/dev/null || { echo "mpirun not found: skipped"; exit 77; }
mode=$1 flashcov=$2
shift 2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# Containers often forbid the cross-memory attach of OpenMPI's shared-memory transport.
export OMPI_MCA_btl_vader_single_copy_mechanism=none
mpi=(mpirun --allow-run-as-root --oversubscribe)

# Every file of folder $1 but run.json equal to $2's; run.json of $2 has mpi.ranks = $3.
compare() {
  local a=$1 b=$2 n=$3 f
  [ "$(cd "$a" && ls)" = "$(cd "$b" && ls)" ] || { echo "different file lists"; exit 1; }
  for f in $(cd "$a" && ls); do
    [ "$f" = run.json ] && continue
    cmp "$a/$f" "$b/$f" || { echo "$f differs"; exit 1; }
  done
  /usr/bin/python3 - "$a/run.json" "$b/run.json" "$n" <<'PY'
import json, sys
plain, ranked, n = json.load(open(sys.argv[1])), json.load(open(sys.argv[2])), int(sys.argv[3])
assert "mpi" not in plain, "a plain run.json has no mpi object"
m = ranked["mpi"]
assert m["ranks"] == n, m
for key in ("triangles", "halo_triangles", "task_points", "peak_rss_bytes"):
    assert len(m[key]) == n, (key, m)
assert all(h <= t for h, t in zip(m["halo_triangles"], m["triangles"])), m
assert all(r > 0 for r in m["peak_rss_bytes"]), m
print("mpi:", m)
PY
}

case $mode in
  same)
    n=$1 scene=$2
    shift 2
    "$flashcov" evaluate "$scene" --out "$tmp/plain" --per-point "$tmp/plain.csv" --quiet "$@"
    "${mpi[@]}" -np "$n" "$flashcov" evaluate "$scene" --out "$tmp/mpi" --per-point "$tmp/mpi.csv" \
      --quiet "$@"
    cmp "$tmp/plain.csv" "$tmp/mpi.csv" || { echo "per-point CSV differs"; exit 1; }
    compare "$tmp/plain" "$tmp/mpi" "$n"
    ;;
  parts)
    n=$1 scene=$2 may_hold_all=
    shift 2
    if [ "${1:-}" = --may-hold-all ]; then
      may_hold_all=$1
      shift
    fi
    outputs=(--outputs report,sensors_csv,sensors_ply,coverage_ply,heatmap,sensor_maps,geo)
    "$flashcov" evaluate "$scene" --out "$tmp/plain" "${outputs[@]}" --per-point "$tmp/plain.csv" \
      "$@" >"$tmp/plain.out" 2>&1
    "${mpi[@]}" -np "$n" "$flashcov" evaluate "$scene" --out "$tmp/mpi" "${outputs[@]}" \
      --per-point "$tmp/mpi.csv" "$@" >"$tmp/mpi.out" 2>&1
    cmp "$tmp/plain.csv" "$tmp/mpi.csv" || { echo "per-point CSV differs"; exit 1; }
    # The setup summary and warnings, combined over the parts, as one process prints them.
    diff <(grep -E '^(mesh|warning):' "$tmp/plain.out") <(grep -E '^(mesh|warning):' "$tmp/mpi.out") ||
      { echo "setup lines differ"; exit 1; }
    compare "$tmp/plain" "$tmp/mpi" "$n"
    # The setup summary's triangle count: the whole mesh, which no rank holds at N > 1.
    total=$(sed -n 's/.*; \([0-9]*\) triangles,.*/\1/p' "$tmp/plain.out")
    /usr/bin/python3 - "$tmp/mpi/run.json" "$tmp/plain/report.json" "$n" "$total" "$may_hold_all" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))["mpi"]
points, n, total = json.load(open(sys.argv[2]))["task_points"], int(sys.argv[3]), int(sys.argv[4])
assert sum(m["task_points"]) == points, (m, points)
assert m["triangles"] == m["halo_triangles"], m
assert all(0 < t <= total for t in m["triangles"]), (m, total)
if n == 1:
    assert m["triangles"] == [total], (m, total)
elif sys.argv[5] != "--may-hold-all":
    assert max(m["triangles"]) < total, (m, total)
PY
    ;;
  optimize)
    n=$1 scene=$2
    shift 2
    "$flashcov" optimize "$scene" --out "$tmp/plain" --quiet "$@"
    # The other ranks stage in folders of their own under $TMPDIR, removed as they exit.
    mkdir "$tmp/ranks"
    TMPDIR=$tmp/ranks "${mpi[@]}" -np "$n" "$flashcov" optimize "$scene" --out "$tmp/mpi" --quiet "$@"
    compare "$tmp/plain" "$tmp/mpi" "$n"
    [ -z "$(ls "$tmp/ranks")" ] || { echo "a rank left its staging folder"; exit 1; }
    ;;
  optimize-parts)
    n=$1 scene=$2 may_hold_all=
    shift 2
    if [ "${1:-}" = --may-hold-all ]; then
      may_hold_all=$1
      shift
    fi
    outputs=(--outputs report,trajectory,optimized_scene,heatmap)
    "$flashcov" optimize "$scene" --out "$tmp/plain" "${outputs[@]}" "$@" >"$tmp/plain.out" 2>&1
    mkdir "$tmp/ranks"
    TMPDIR=$tmp/ranks "${mpi[@]}" -np "$n" "$flashcov" optimize "$scene" --out "$tmp/mpi" \
      "${outputs[@]}" "$@" >"$tmp/mpi.out" 2>&1
    [ -z "$(ls "$tmp/ranks")" ] || { echo "a rank left its staging folder"; exit 1; }
    [ "$(cd "$tmp/plain" && ls)" = "$(cd "$tmp/mpi" && ls)" ] || { echo "different file lists"; exit 1; }
    for f in $(cd "$tmp/plain" && ls); do
      [ "$f" = run.json ] || [ "$f" = report.json ] && continue
      cmp "$tmp/plain/$f" "$tmp/mpi/$f" || { echo "$f differs"; exit 1; }
    done
    diff <(grep -E '^(mesh|warning|final):' "$tmp/plain.out") \
      <(grep -E '^(mesh|warning|final):' "$tmp/mpi.out") || { echo "summary lines differ"; exit 1; }
    total=$(sed -n 's/.*; \([0-9]*\) triangles,.*/\1/p' "$tmp/plain.out")
    /usr/bin/python3 - "$tmp/plain" "$tmp/mpi" "$n" "$total" "$may_hold_all" <<'PY'
import json, sys
plain, ranked = (json.load(open(d + "/report.json")) for d in sys.argv[1:3])
n, total = int(sys.argv[3]), int(sys.argv[4])
for r in (plain, ranked):
    r.pop("rays_cast")
assert plain == ranked, "report.json differs beyond rays_cast"
m = json.load(open(sys.argv[2] + "/run.json"))["mpi"]
assert m["ranks"] == n, m
assert sum(m["task_points"]) == plain["task_points"], (m, plain["task_points"])
assert all(0 < t <= total for t in m["triangles"]), (m, total)
if n > 1 and sys.argv[5] != "--may-hold-all":
    assert max(m["triangles"]) < total, (m, total)
print("mpi:", m)
PY
    ;;
  fail-mesh | fail-block | fail-block-optimize | fail-map | fail-root-write-optimize)
    scene=$1 cmd=evaluate
    shift
    out=$tmp/out
    if [ "$mode" = fail-block-optimize ] || [ "$mode" = fail-root-write-optimize ]; then
      cmd=optimize
    fi
    rank0=("$flashcov" "$cmd" "$scene" --out "$out" --quiet "$@")
    if [ "$mode" = fail-mesh ]; then
      # Rank 1's scene names a mesh that ends before its header's vertex count.
      printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n' >"$tmp/bad.ply"
      printf 'scene:\n  mesh: %s\n' "$tmp/bad.ply" >"$tmp/bad.yaml"
      sed -n '/^models:/,$p' "$scene" >>"$tmp/bad.yaml"
      rank1=("$flashcov" evaluate "$tmp/bad.yaml" --out "$out" --quiet "$@")
      want=2
    elif [ "$mode" = fail-root-write-optimize ]; then
      rank0=(env FLASHCOV_FAIL_AT=write:1 "${rank0[@]}")
      rank1=("$flashcov" "$cmd" "$scene" --out "$out" --quiet "$@")
      want=1
    elif [ "$mode" = fail-map ]; then
      rank1=(env FLASHCOV_FAIL_AT=map:2 "$flashcov" "$cmd" "$scene" --out "$out" --quiet "$@")
      want=1
    else
      rank1=(env FLASHCOV_FAIL_AT=block:1 "$flashcov" "$cmd" "$scene" --out "$out" --quiet "$@")
      want=1
    fi
    set +e
    # Rank 0 records its own exit status: mpirun aborts the job once a rank exits non-zero, so
    # the file shows that rank 0 left by itself, with the job's status, before that.
    timeout 60 "${mpi[@]}" -np 1 sh -c '"$@"; echo $? >"$0"' "$tmp/status0" \
      "${rank0[@]}" : -np 1 "${rank1[@]}" 2>"$tmp/err"
    status=$?
    set -e
    cat "$tmp/err"
    [ $status -ne 124 ] || { echo "hung: stopped by the timeout"; exit 1; }
    [ $status -eq $want ] || { echo "exit status $status, expected $want"; exit 1; }
    [ "$(cat "$tmp/status0" 2>/dev/null)" = $want ] || { echo "rank 0 did not exit $want"; exit 1; }
    [ "$(grep -c '^error: ' "$tmp/err")" = 1 ] || { echo "expected one error line"; exit 1; }
    if [ "$mode" = fail-mesh ]; then grep -q "bad.ply" "$tmp/err" || { echo "the line names no file"; exit 1; }; fi
    [ ! -e "$out" ] || { echo "the output folder was written"; exit 1; }
    ;;
  *)
    echo "unknown mode $mode"
    exit 2
    ;;
esac
echo "ok: $mode"
