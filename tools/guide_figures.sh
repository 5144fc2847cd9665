#!/usr/bin/env bash
# Regenerates every figure of the guide (docs/guide/) from the code.
#
#   tools/guide_figures.sh            # the guide's figures, into docs/guide/figures (2-3 minutes)
#   tools/guide_figures.sh --quick D  # the same figures at a small size into D (CI: the guide
#                                     # cannot rot: every command it shows still runs)
#
# Uses target/debug/probelight (built first if missing; PROBELIGHT=path picks another binary)
# and Graphviz's `dot` for the render-graph pictures (tools/setup.sh installs it).
set -euo pipefail

cd "$(dirname "$0")/.."
size=256
out=docs/guide/figures
if [ "${1:-}" = "--quick" ]; then
  size=64
  out=${2:?"--quick needs an output folder"}
fi
mkdir -p "$out"
probelight=${PROBELIGHT:-target/debug/probelight}
[ -x "$probelight" ] || cargo build --quiet
command -v dot >/dev/null || { echo "guide_figures: Graphviz 'dot' not found (run tools/setup.sh)" >&2; exit 1; }
# The full size runs without the validation layer (faster); the quick one keeps the debug
# build's default (on).
[ "$size" = 64 ] || export PROBELIGHT_VALIDATION=${PROBELIGHT_VALIDATION:-0}

render() { "$probelight" render --width "$size" --height "$size" "$@" >/dev/null; }
render_at() { # render_at SIZE [render options]
  local at=$1; shift
  "$probelight" render --width "$at" --height "$at" "$@" >/dev/null
}
graph_svg() { # graph_svg NAME [graph options]: the compiled frame as a picture
  local name=$1; shift
  "$probelight" graph --width "$size" --height "$size" "$@" --dot "$out/$name.dot" >/dev/null
  dot -Tsvg "$out/$name.dot" -o "$out/$name.svg"
  rm "$out/$name.dot"
}
step() { echo "guide_figures: $*"; }

step "1 running it"
render --out "$out/01-first-render.png"

step "2 lights over the map"
for method in uniform median-cut variance-min; do
  "$probelight" lights --env assets/studio.exr --lights 64 --method "$method" \
    --plot "$out/02-lights-$method.png" >/dev/null
done

step "3 shadow maps"
render --no-shadows --out "$out/03-no-shadows.png"
render --out "$out/03-shadows.png"
for bias in 0 1; do
  render --lights 4 --no-glow --shadow-bias "$bias" --accumulate 1 --out "$out/03-bias-$bias.png"
done
for map in 0 5; do
  render --debug-view "shadow-map:$map" --out "$out/03-shadow-map-$map.png"
done

step "4 the G-buffer"
for target in depth normal facet-normal base-colour roughness-metallic reflection; do
  render --debug-view "$target" --out "$out/04-gbuffer-$target.png"
done

step "5 light batches"
graph_svg 05-graph-batches-of-4 --lights 16 --batch 4 --no-glow
render --debug-view shadow-lookups --out "$out/05-shadow-lookups.png"

step "6 glow, supersampling, tone mapping"
render --no-glow --out "$out/06-no-glow.png"
render --glow-strength 0.3 --out "$out/06-glow.png"
render --debug-view glow-level:2 --out "$out/06-glow-level-2.png"
render_at $((size / 2)) --ssaa 1 --accumulate 1 --out "$out/06-ssaa-1.png"
render_at $((size / 2)) --ssaa 2 --accumulate 1 --out "$out/06-ssaa-2.png"
for e in 0.5 2; do
  render --exposure "$e" --out "$out/06-exposure-$e.png"
done

step "7 the render graph"
graph_svg 07-frame
graph_svg 07-frame-ssaa-2 --ssaa 2

step "8 measuring"
scene=tests/reference/spot_studio.toml
"$probelight" render "$scene" --no-glow --lights 64 --out "$out/08-studio.exr" >/dev/null
"$probelight" compare "$out/08-studio.exr" tests/reference/spot_studio.exr \
  --error-map "$out/08-error-map.png" > "$out/08-compare.txt"
rm "$out/08-studio.exr"
"$probelight" render "$scene" --no-glow --lights 64 --trace "$out/08-trace.json" \
  --out "$out/08-studio.png" >/dev/null
"$probelight" render "$scene" --no-glow --lights 64 --accumulate 1 --trace "$out/08-trace.png" \
  --out "$out/08-trace-frame.png" >/dev/null
rm "$out/08-trace-frame.png"

# Every picture the guide shows was made (a renamed figure fails here, not on the forge).
missing=0
for figure in $(grep -oh 'figures/[A-Za-z0-9._-]*' docs/guide/*.md | sort -u); do
  [ -s "$out/${figure#figures/}" ] || { echo "guide_figures: docs/guide shows $figure, not made" >&2; missing=1; }
done
[ "$missing" = 0 ]
step "done: $(find "$out" -type f | wc -l) files in $out"
