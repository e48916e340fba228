#!/usr/bin/env bash
# Byte-compares what two quadraster binaries render: every scene file under scenes/
# (top level, specular/, glints/, perf/) at 320x180, with its own materials and with
# each --specular-aa method, written as EXR (raw f32, so any changed bit shows).
# Speed work must leave every one identical.
#
#   cargo build --release && cp target/release/quadraster target/quadraster-new
#   git checkout OLD && cargo build --release && cp target/release/quadraster target/quadraster-old
#   bash scenes/perf/compare_binaries.sh target/quadraster-old target/quadraster-new
#   QUADRASTER_SIMD=portable bash scenes/perf/compare_binaries.sh ...   # per SIMD level
#
# Scenes the old binary cannot render (one older than a scene's features, e.g. the
# compressed .obj.gz meshes) are reported as skipped; one the new binary cannot render
# counts as a difference. Exits 1 if any pair differs.
set -uo pipefail
if [ $# -ne 2 ]; then
    echo "usage: $0 OLD_BINARY NEW_BINARY" >&2
    exit 2
fi
old=$1 new=$2
cd "$(dirname "$0")/../.."
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
compared=0 differ=0
for scene in scenes/*.toml scenes/specular/*.toml scenes/glints/*.toml scenes/perf/*.toml; do
    for aa in "" none kaplanyan16 tokuyoshi19 tokuyoshi21 tokuyoshi21-axis-aligned normal-variance; do
        args=(render "$scene" --width 320 --height 180)
        [ -n "$aa" ] && args+=(--specular-aa "$aa")
        tag="$(basename "$scene" .toml)${aa:+ ($aa)}"
        if ! "$old" "${args[@]}" -o "$tmp/old.exr" >/dev/null 2>"$tmp/err"; then
            echo "skipped $tag: $(tail -1 "$tmp/err")"
            continue
        fi
        if ! "$new" "${args[@]}" -o "$tmp/new.exr" >/dev/null 2>"$tmp/err"; then
            echo "FAILED  $tag: the new binary: $(tail -1 "$tmp/err")"
            differ=$((differ + 1))
            continue
        fi
        compared=$((compared + 1))
        if ! cmp -s "$tmp/old.exr" "$tmp/new.exr"; then
            echo "DIFFERS $tag"
            differ=$((differ + 1))
        fi
    done
done
echo "compared $compared renders (QUADRASTER_SIMD=${QUADRASTER_SIMD:-default}): $differ differ"
[ "$differ" -eq 0 ]
