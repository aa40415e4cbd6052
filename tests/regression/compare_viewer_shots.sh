#!/usr/bin/env bash
# Pixel-for-pixel comparison of the viewer page of two flashcov builds, for refactors of
# apps/viewer that must change nothing: tests/viewer/viewer_test.mjs runs each build's
# flashcov (which writes its build's viewer.html) on Delft and Linz district, with every
# check, and saves its screenshots (each field, the top view, a frame of the reduced model,
# a pick); the screenshots of the two builds must be the same bytes.
#   tests/regression/compare_viewer_shots.sh OLD_FLASHCOV NEW_FLASHCOV
# Needs node, Chromium and apps/viewer's node_modules (tests/README.md, "Viewer"). Exit 0 when
# every check passes and every screenshot is identical.
set -uo pipefail
old=$(realpath "$1"); new=$(realpath "$2")
repo=$(cd "$(dirname "$0")/../.." && pwd)
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
status=0
for side in old new; do
  bin=$old; [ $side = new ] && bin=$new
  for scene in delft linz_district; do
    node "$repo/tests/viewer/viewer_test.mjs" --flashcov "$bin" --scene "$repo/data/scenes/$scene.yaml" \
      --out "$work/run_${side}_$scene" --shots "$work/$side" >"$work/$side.$scene.log" 2>&1 ||
      { echo "$side $scene: the browser checks failed"; grep FAIL "$work/$side.$scene.log"; status=1; }
  done
done
count=0
for f in "$work"/old/*.png; do
  name=$(basename "$f")
  if ! cmp -s "$f" "$work/new/$name"; then echo "$name differs"; status=1; fi
  count=$((count + 1))
done
[ "$(ls "$work/new" | wc -l)" = "$count" ] || { echo "different screenshot lists"; status=1; }
[ $status = 0 ] && echo "identical: $count screenshots"
exit $status
