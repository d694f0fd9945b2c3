#!/usr/bin/env bash
# mdlc's cut per pixel with the shader's bounds against the hand-written ones, on a grid of
# 4x4 crops of scenes/tableau-dof.toml at 256 eye rays (docs/PERFORMANCE.md, issue 25's
# glossy-crop target: shader cut <= 1.5x hand-written). Cut sizes do not depend on the
# machine's load. Prints "crop shader-cut hand-written-cut ratio" per crop.
#
#   scripts/glossy-cut-scan.sh [X0 X1 Y0 Y1 STEP]     # default: the whole frame every 20 px
set -euo pipefail
cd "$(dirname "$0")/.."
shadecut=${SHADECUT:-target/release/shadecut}
x0=${1:-10} x1=${2:-230} y0=${3:-10} y1=${4:-170} step=${5:-20}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for y in $(seq "$y0" "$step" "$y1"); do
    for x in $(seq "$x0" "$step" "$x1"); do
        crop="$x,$y,$((x + 4)),$((y + 4))"
        for bounds in interval analytic; do
            "$shadecut" render scenes/tableau-dof.toml --integrator mdlc --spp 256 --set vpl.indirect=50000 \
                --set lightcuts.bounds=$bounds --threads 1 --seed 1 --crop "$crop" \
                --output "$work/$bounds.exr" --stats "$work/$bounds.json" >/dev/null 2>&1
        done
        python3 - "$crop" "$work" <<'PY'
import json, sys
crop, work = sys.argv[1], sys.argv[2]
cut = lambda b: json.load(open(f"{work}/{b}.json"))["values"]["cut_size_mean"]
s, h = cut("interval"), cut("analytic")
print(crop, round(s, 1), round(h, 1), round(s / h, 3) if h > 0 else "nan")
PY
    done
done
