#!/usr/bin/env bash
# The viewer's frame rate beside the headless frame's (no readback) on the default scene at
# 1280x720, per shading mode and backend, in one run: `game view --measure-frames` under Xvfb
# renders blocks of headless frames (Renderer::render_timed: submitted and waited for) between
# blocks of window frames in the same process, so that both see the same machine load; the
# ratio is the window's rate over the headless rate (medians). `game bench --only default`
# (its own process, run just before) is printed beside as a cross-check.
#
#   scripts/viewer_ratio.sh [FRAMES] [BACKENDS]     e.g. scripts/viewer_ratio.sh 60 "vulkan gl"
#
# Needs a release build (cargo build --release -p game), xvfb-run and jq. The split is where
# the window's frame time went (render, overlay, acquire, compose, present; means, in ms).
set -euo pipefail
frames=${1:-60}
backends=${2:-vulkan gl}
game=${GAME:-target/release/game}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$tmp}
printf '| backend | mode | headless ms | headless fps | viewer ms | viewer fps | viewer / headless | bench ms | viewer split (render, overlay, acquire, compose, present ms) |\n'
printf '|---|---|---|---|---|---|---|---|---|\n'
for backend in $backends; do
    WGPU_BACKEND=$backend "$game" bench --only default --modes phong,gouraud,flat \
        --frames "$frames" --out "$tmp/bench-$backend" >/dev/null 2>"$tmp/bench-$backend.log" ||
        { cat "$tmp/bench-$backend.log" >&2; exit 1; }
    WGPU_BACKEND=$backend xvfb-run -a -s "-screen 0 1280x720x24" \
        "$game" view --measure-frames "$frames" >"$tmp/view-$backend.txt" 2>"$tmp/view-$backend.log" ||
        { cat "$tmp/view-$backend.log" >&2; exit 1; }
    for mode in phong gouraud flat; do
        bench=$(jq -r --arg m "$mode" \
            '.cells[] | select(.scene == "default" and .mode == $m) | .wall.median_ms' \
            "$tmp/bench-$backend/report.json")
        line=$(grep "^measure $mode " "$tmp/view-$backend.txt")
        field() { echo "$line" | awk -v k="$1" '{ for (i = 1; i < NF; i++) if ($i == k) print $(i + 1) }'; }
        viewer=$(field median_ms)
        headless=$(field headless_median_ms)
        split="$(field render), $(field overlay), $(field acquire), $(field compose), $(field present)"
        awk -v b="$backend" -v m="$mode" -v h="$headless" -v v="$viewer" -v n="$bench" -v s="$split" 'BEGIN {
            printf "| %s | %s | %.1f | %.1f | %.1f | %.1f | %.0f%% | %.1f | %s |\n", b, m, h, 1000 / h, v, 1000 / v, 100 * h / v, n, s
        }'
    done
done
