#!/usr/bin/env bash
# scripts/table1.sh: a row of the paper's Table 1 (multidimensional lightcuts) beside ours,
# written to the scene's own section of docs/TABLE1.md (a run of another scene keeps the
# others' sections). Every figure comes from a shadecut command run here:
#
#   1. `render` of the whole frame with mdlc, once with the shader bounds and once with
#      `--set lightcuts.bounds=analytic` (hand-written ones where a material has a model;
#      BOUNDS=interval runs the shader bounds alone, as the paper's hair rows have no other),
#      under /usr/bin/time -v: triangles, eye rays, VPLs, average cut, VPL / light tree /
#      bounds-compilation / render times (from `--stats`), peak RSS.
#   2. Brute force of all pairs, estimated: SAMPLES pixels drawn uniformly (with
#      replacement) from the frame by a hash of SAMPLE_SEED, each rendered alone
#      (`--crop x,y,x+1,y+1 --integrator brute --threads 1`); the mean render-phase time per
#      pixel times the frame's pixels, divided by THREADS (perfect scaling, which flatters
#      brute force), with a 95% Student-t confidence interval.
#   3. The check of that extrapolation: one EXACT_CROP rendered by brute force in one
#      process against the sum of its pixels rendered alone.
#   4. Error: each sample pixel rendered alone by mdlc (the same bits as in the whole frame:
#      per-pixel seeding, tests/render_determinism.rs) and `shadecut compare`d with its brute
#      pixel; and `compare` of mdlc against brute on EXACT_CROP.
#
# The full run (hours on 2 cores; do not run it on a shared machine):
#   cargo build --release && scripts/table1.sh
# A smoke run at a reduced size (what the committed docs/TABLE1.md was made with):
#   SET="render.width=32 render.height=24" SPP=4 SAMPLES=8 EXACT_CROP=15,11,17,13 THREADS=1 scripts/table1.sh
#
# With the paper's 50,000 indirect *VPLs* rather than its setting of 50,000 (our key counts
# light paths; scenes/tableau-paper.toml): SET="vpl.indirect=244000" scripts/table1.sh
#
# The fur row (scenes/fur-10m.toml, beside the paper's Big Buck Bunny and Chinchilla rows):
#   SCENE=scenes/fur-10m.toml BOUNDS=interval SAMPLES=32 scripts/table1.sh
#
# Environment (defaults in brackets): SCENE [scenes/tableau-paper.toml], OUT [docs/TABLE1.md],
# WORK [target/table1: renders, stats, logs], BIN [target/release/shadecut], THREADS [nproc]
# for the whole-frame renders, SAMPLES [64], SAMPLE_SEED [1], EXACT_CROP [318,238,322,242],
# SET [none: space-separated scene keys, each passed as --set KEY=VALUE], SPP [the scene's],
# BOUNDS ["interval analytic": the bound kinds, shader and hand-written].
set -euo pipefail
cd "$(dirname "$0")/.."

# The command as given, for the table's record: the variables set in the environment.
COMMAND=""
for v in SCENE OUT WORK BIN THREADS SAMPLES SAMPLE_SEED EXACT_CROP SET SPP BOUNDS; do
    [ -n "${!v+x}" ] && COMMAND+="$v=\"${!v}\" "
done
COMMAND+="scripts/table1.sh"

SCENE=${SCENE:-scenes/tableau-paper.toml}
OUT=${OUT:-docs/TABLE1.md}
WORK=${WORK:-target/table1}
BIN=${BIN:-target/release/shadecut}
THREADS=${THREADS:-$(nproc)}
SAMPLES=${SAMPLES:-64}
SAMPLE_SEED=${SAMPLE_SEED:-1}
EXACT_CROP=${EXACT_CROP:-318,238,322,242}
SET=${SET:-}
SPP=${SPP:-}
BOUNDS=${BOUNDS:-interval analytic}
for b in $BOUNDS; do [[ $b == interval || $b == analytic ]] || { echo "table1.sh: BOUNDS: \`$b\` is not interval or analytic" >&2; exit 1; }; done
[[ " $BOUNDS " == *" interval "* ]] || { echo "table1.sh: BOUNDS must hold interval (the shader bounds' row)" >&2; exit 1; }

die() { echo "table1.sh: $*" >&2; exit 1; }
[ -x "$BIN" ] || die "$BIN not found: run cargo build --release first"
command -v jq >/dev/null || die "needs jq"
[ -x /usr/bin/time ] || die "needs /usr/bin/time (GNU time, for the peak RSS)"
(( SAMPLES >= 2 )) || die "SAMPLES must be at least 2 (for the confidence interval)"
mkdir -p "$WORK"

ARGS=()
for kv in $SET; do ARGS+=(--set "$kv"); done
[ -n "$SPP" ] && ARGS+=(--spp "$SPP")

# A key of the scene's table [$1], or its `--set $1.KEY=` override.
scene_key() {
    local v
    v=$(awk -v t="[$1]" -v k="$2" '/^\[/{r=($0 == t)} r && $1==k && $2=="=" {print $3; exit}' "$SCENE")
    for kv in $SET; do [[ $kv == $1.$2=* ]] && v=${kv#*=}; done
    echo "$v"
}
WIDTH=$(scene_key render width); HEIGHT=$(scene_key render height)
[[ $WIDTH =~ ^[0-9]+$ && $HEIGHT =~ ^[0-9]+$ ]] || die "cannot read render.width/height of $SCENE"
PIXELS=$((WIDTH * HEIGHT))

# `render` with the common arguments; stats JSON to $WORK/$1.json, the image to $WORK/$1.exr.
render() {
    local name=$1; shift
    "$BIN" render "$SCENE" "${ARGS[@]}" -q --stats "$WORK/$name.json" -o "$WORK/$name.exr" "$@" >"$WORK/$name.log" 2>&1 || { cat "$WORK/$name.log" >&2; die "render $name failed"; }
}
phase() { jq -r --arg p "$2" '[.phases[] | select(.name == $p) | .seconds] | add // 0' "$WORK/$1.json"; }
count() { jq -r ".counts.$2 // 0" "$WORK/$1.json"; }
value() { jq -r ".values.$2 // 0" "$WORK/$1.json"; }
calc() { awk "BEGIN { printf \"$1\", $2 }"; }

echo "table1.sh: ${WIDTH}x${HEIGHT}, whole-frame renders on $THREADS threads, $SAMPLES brute sample pixels" >&2

has_bounds() { [[ " $BOUNDS " == *" $1 "* ]]; }

# 1. The whole frame, shader and hand-written bounds.
for b in $BOUNDS; do
    echo "table1.sh: mdlc, $b bounds, the whole frame" >&2
    /usr/bin/time -v -o "$WORK/mdlc-$b.time" "$BIN" render "$SCENE" "${ARGS[@]}" -q --threads "$THREADS" --set lightcuts.bounds=$b \
        --stats "$WORK/mdlc-$b.json" -o "$WORK/mdlc-$b.exr" >"$WORK/mdlc-$b.log" 2>&1 || { cat "$WORK/mdlc-$b.log" >&2; die "mdlc ($b) failed"; }
done
rss_mib() { awk -F': ' '/Maximum resident set size/ { printf "%.0f", $2 / 1024 }' "$WORK/$1.time"; }

# 2. and 4. The seeded sample of pixels: brute and mdlc (both bounds) on each, alone.
hash() { # a SplitMix64 step of (seed, k), non-negative
    local z=$(( ($1 * 0x9E3779B97F4A7C15 + $2 * 0xBF58476D1CE4E5B9 + 0x94D049BB133111EB) ))
    z=$(( (z ^ ((z >> 30) & 0x3FFFFFFFF)) * 0xBF58476D1CE4E5B9 ))
    z=$(( (z ^ ((z >> 27) & 0x1FFFFFFFFF)) * 0x94D049BB133111EB ))
    echo $(( (z ^ ((z >> 31) & 0x1FFFFFFFF)) & 0x7FFFFFFFFFFFFFFF ))
}
: >"$WORK/sample.tsv"
for ((k = 0; k < SAMPLES; k++)); do
    p=$(( $(hash "$SAMPLE_SEED" "$k") % PIXELS ))
    x=$((p % WIDTH)); y=$((p / WIDTH))
    crop="$x,$y,$((x + 1)),$((y + 1))"
    echo "table1.sh: sample $((k + 1))/$SAMPLES, pixel ($x, $y)" >&2
    render "brute-$k" --integrator brute --threads 1 --crop "$crop"
    line="$k	$x	$y	$(phase "brute-$k" "render brute")"
    for b in interval analytic; do
        if ! has_bounds $b; then line+="	0	0	0"; continue; fi
        render "px-$b-$k" --integrator mdlc --threads 1 --crop "$crop" --set lightcuts.bounds=$b
        "$BIN" compare "$WORK/px-$b-$k.exr" "$WORK/brute-$k.exr" >"$WORK/cmp-$b-$k.txt"
        line+="	$(awk '/^mean relative error/ {r=$4} /^mean difference/ {d=($4+$6+$8)/3} /^pixels counted/ {n=$3} END {printf "%s\t%s\t%s", r, d, n}' "$WORK/cmp-$b-$k.txt")"
    done
    echo "$line" >>"$WORK/sample.tsv"
done
# Columns: k x y brute_s  rel_s3 diff_s3 counted_s3  rel_hw diff_hw counted_hw (0 0 0 when
# the hand-written bounds were not run).

# The 95% two-sided Student-t quantile for n - 1 degrees of freedom (the next smaller
# tabulated df, so the interval errs wide).
t95() {
    awk -v df="$1" 'BEGIN { split("1 2 3 4 5 6 7 8 9 10 12 15 20 25 30 40 60 120", d, " "); split("12.706 4.303 3.182 2.776 2.571 2.447 2.365 2.306 2.262 2.228 2.179 2.131 2.086 2.060 2.042 2.021 2.000 1.980", t, " ");
        q = 1.960; for (i = 18; i >= 1; i--) if (df >= d[i]) { q = t[i]; break } if (df < 1) q = 12.706; print q }'
}
read -r BRUTE_MEAN BRUTE_SD <<<"$(awk -F'\t' '{ s += $4; q += $4 * $4; n++ } END { m = s / n; v = (q - n * m * m) / (n - 1); if (v < 0) v = 0; printf "%.9g %.9g", m, sqrt(v) }' "$WORK/sample.tsv")"
T=$(t95 $((SAMPLES - 1)))
BRUTE_HALF=$(calc "%.9g" "$T * $BRUTE_SD / sqrt($SAMPLES)")
# Brute force of the whole frame on THREADS threads: render time, plus the VPLs it needs too.
BRUTE_EST=$(calc "%.9g" "$BRUTE_MEAN * $PIXELS / $THREADS")
BRUTE_LO=$(calc "%.9g" "($BRUTE_MEAN - $BRUTE_HALF) * $PIXELS / $THREADS")
BRUTE_HI=$(calc "%.9g" "($BRUTE_MEAN + $BRUTE_HALF) * $PIXELS / $THREADS")

# 3. The exact crop: brute in one process, against its pixels alone; mdlc on it, compared.
IFS=, read -r cx0 cy0 cx1 cy1 <<<"$EXACT_CROP"
echo "table1.sh: the exact crop $EXACT_CROP" >&2
render exact-brute --integrator brute --threads 1 --crop "$EXACT_CROP"
EXACT_S=$(phase exact-brute "render brute")
SUM_S=0
for ((y = cy0; y < cy1; y++)); do
    for ((x = cx0; x < cx1; x++)); do
        render "exact-px-$x-$y" --integrator brute --threads 1 --crop "$x,$y,$((x + 1)),$((y + 1))"
        SUM_S=$(calc "%.9g" "$SUM_S + $(phase "exact-px-$x-$y" "render brute")")
    done
done
EXACT_N=$(((cx1 - cx0) * (cy1 - cy0)))
for b in $BOUNDS; do
    render "exact-mdlc-$b" --integrator mdlc --threads 1 --crop "$EXACT_CROP" --set lightcuts.bounds=$b
    "$BIN" compare "$WORK/exact-mdlc-$b.exr" "$WORK/exact-brute.exr" >"$WORK/exact-cmp-$b.txt"
done

# The table: the paper's rows for this kind of scene (../shared/notes/ALGORITHMS.md 3.2), and
# ours, one per bound kind run.
case $(basename "$SCENE") in
    tableau*)
        TITLE="Tableau"
        PAPER_ROWS=("| paper, hand-written bounds | 630,843 | 256 | 5,000 | 50,000 | 850.1 | 0.5 s | | 174.5 s | 175.8 s | 1475x | | |"
                    "| paper, shader bounds | 630,843 | 256 | 5,000 | 50,000 | 2,376.6 | 20.3 s | | 438.9 s | 459.2 s | 601x | | |")
        TRIANGLES_NOTE="all generated but the table and the floor (\`type = \"generated\"\`, the same bits for the same seed: tests/scene_generator.rs)"
        ANALYTIC_NOTE="hand-written bounds where a material has a model (diffuse, Phong, Ward), shader bounds on the marble and über materials, which have none" ;;
    fur*|furry*)
        TITLE="Fur (the paper's hair rows)"
        PAPER_ROWS=("| paper, Big Buck Bunny, shader bounds | 10,218,262 | 32 | 5,000 | 50,000 | 1,087.7 | 167.7 s | | 480.6 s | 647.6 s | 311x | | |"
                    "| paper, Chinchilla, shader bounds | 11,020,943 | 32 | 5,000 | 50,000 | 1,223.1 | 168.8 s | | 347.5 s | 516.3 s | 282x | | |")
        TRIANGLES_NOTE="nearly all of them fur strands grown when the scene loads (\`type = \"fur\"\`, the same triangles for the same scene: tests/fur_scale.rs)"
        ANALYTIC_NOTE="hand-written bounds where a material has a model (here the diffuse ground and skin; the Kajiya-Kay fur has none, as in the paper, whose hair rows have shader bounds only)" ;;
    *)
        TITLE=$(basename "$SCENE" .toml)
        PAPER_ROWS=()
        TRIANGLES_NOTE="as the scene file makes them"
        ANALYTIC_NOTE="hand-written bounds where a material declares an \`analytic\` model, shader bounds on the others" ;;
esac

fmt_int() { echo "$1" | sed -e ':a' -e 's/\([0-9]\)\([0-9]\{3\}\)\($\|,\)/\1,\2\3/' -e 'ta'; }
secs() { calc "%.3g s" "$1"; }
mdlc_total() { calc "%.9g" "$(phase "$1" vpls) + $(phase "$1" "light tree") + $(phase "$1" "compile bounds") + $(phase "$1" "render mdlc")"; }
sample_err() { # column offset of the bounds kind: mean relative error, mean signed difference, pixels above 2%
    awk -F'\t' -v c="$1" '$(c + 2) > 0 { r += $c; d += $(c + 1); n++; if ($c > 0.02) a++ } END { if (n) printf "%.2f%% mean rel. (%d of %d pixels > 2%%), mean shift %+.2f%%", 100 * r / n, a, n, d / n; else printf "n/a" }' "$WORK/sample.tsv"
}
rel_of() { awk '/^mean relative error/ { printf "%.2f%%", 100 * $4 }' "$1"; }
shift_of() { awk '/^mean difference/ { printf "R %s G %s B %s", $4, $6, $8 }' "$1"; }
row() { # label, stats name, the sample's error column
    local j=$2 total; total=$(mdlc_total "$j")
    echo "| $1 | $(fmt_int "$(count "$j" primitives)") | $(count "$j" spp) | $(fmt_int "$(count "$j" vpls_direct)") | $(fmt_int "$(count "$j" vpls_indirect)") | $(calc "%.1f" "$(value "$j" cut_size_mean)") | $(secs "$(phase "$j" vpls)") | $(secs "$(phase "$j" "light tree")") | $(secs "$(phase "$j" "render mdlc")") | $(secs "$total") | $(calc "%.0fx" "$BRUTE_EST / $total") ($(calc "%.0f" "$BRUTE_LO / $total")-$(calc "%.0f" "$BRUTE_HI / $total")) | $(sample_err "$3") | $(rss_mib "$j") MiB |"
}
SMOKE=""
if [[ -n $SPP || " $SET" == *" render."* ]]; then
    SMOKE="**A reduced run** (\`SET=\"$SET\"\`, \`SPP=$SPP\`): the paper's scene and settings except what these change (a smaller frame has wider pixels, so more pairs per pixel; a few eye rays per pixel say nothing about the paper's setting). The full run is \`cargo build --release && scripts/table1.sh\` (hours on 2 cores)."
elif [ -n "$SET" ]; then
    SMOKE="**The paper's frame and eye rays**, with \`SET=\"$SET\"\` (\`vpl.indirect=244000\` is the setting that leaves the paper's 50,000 indirect VPLs: scenes/tableau-paper.toml)."
fi
CPU=$(awk -F': ' '/^model name/ { print $2; exit }' /proc/cpuinfo)
MEM=$(awk '/^MemTotal/ { printf "%.1f GiB", $2 / 1048576 }' /proc/meminfo)
BEGIN_MARK="<!-- table1.sh: begin $SCENE -->"
END_MARK="<!-- table1.sh: end $SCENE -->"
{
    echo "$BEGIN_MARK"
    echo "## $TITLE: \`$SCENE\`"
    echo
    [ -n "$SMOKE" ] && { echo "$SMOKE"; echo; }
    echo "Made by \`$COMMAND\` at commit $(git describe --always --dirty 2>/dev/null || echo unknown) on $(date -u '+%Y-%m-%d %H:%M UTC'), from \`$SCENE\` at ${WIDTH}x${HEIGHT}."
    echo
    echo "| | triangles | eye rays | direct VPLs | indirect VPLs | avg cut | VPL time | tree time | render | total | speed-up (95% CI) | error vs brute | peak RSS |"
    echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    for r in "${PAPER_ROWS[@]}"; do echo "$r"; done
    has_bounds analytic && row "ours, hand-written bounds" mdlc-analytic 8
    row "ours, shader bounds" mdlc-interval 5
    echo
    if has_bounds analytic; then
        echo "Cut with shader bounds over the cut with hand-written ones: **$(calc "%.2fx" "$(value mdlc-interval cut_size_mean) / $(value mdlc-analytic cut_size_mean)")** (the paper, on Tableau: 2.80x); total time $(calc "%.2fx" "$(mdlc_total mdlc-interval) / $(mdlc_total mdlc-analytic)") (the paper: 2.61x)."
        echo
    fi
    echo "The paper's hardware: dual quad-core Xeon E5440 at 2.83 GHz, 16 GB, Java 1.6 (ray intersection in C++)."
    echo "Ours: $(nproc) cores ($CPU), $MEM; the whole-frame renders with \`--threads $THREADS\`."
    echo
    echo "- **Triangles** are the scene's primitives (\`counts.primitives\`), $TRIANGLES_NOTE."
    echo "- **Indirect VPLs** are those \`vpl.indirect = $(scene_key vpl indirect)\` light paths left (\`counts.vpls_indirect\`): the key counts paths, not VPLs (scenes/tableau-paper.toml says how they map)."
    echo "- **Avg cut** is pairs per pixel (\`values.cut_size_mean\`). Shader bounds are s2 at single points and, over gather clusters, the cluster bound of \`lightcuts.gather_bounds = \"hulls\"\` (the default; \`boxes\` is s3 over the points' boxes).$(has_bounds analytic && echo " \"Hand-written\" is \`--set lightcuts.bounds=analytic\`: $ANALYTIC_NOTE.")"
    echo "- **Total** is VPLs + light tree + bounds compilation ($(secs "$(phase mdlc-interval "compile bounds")") shader bounds$(has_bounds analytic && echo ", $(secs "$(phase mdlc-analytic "compile bounds")") hand-written")) + render; scene loading and the BVH ($(secs "$(phase mdlc-interval "build bvh")")) are left out, as in the paper."
    echo "- **Speed-up** is the estimated brute-force render time of the whole frame over the total."
    echo "- **Error vs brute** is \`shadecut compare\` of each sample pixel rendered by mdlc against the same pixel by brute force (mean relative error of the luminance over pixels above the 1e-3 floor; the mean shift is the mean of the signed R, G, B differences)."
    echo "- **Peak RSS** is /usr/bin/time -v's maximum resident set size of the whole-frame render."
    echo
    echo "### Brute force, estimated from a sample of pixels"
    echo
    echo "$SAMPLES pixels drawn uniformly with replacement (hash of SAMPLE_SEED = $SAMPLE_SEED), each rendered alone with \`--integrator brute --threads 1 --crop x,y,x+1,y+1\` (render phase only):"
    echo "mean $(calc "%.4g" "$BRUTE_MEAN") s per pixel, standard deviation $(calc "%.4g" "$BRUTE_SD") s, 95% CI of the mean ± $(calc "%.4g" "$BRUTE_HALF") s (t = $T, $((SAMPLES - 1)) degrees of freedom)."
    echo "The whole frame, $(fmt_int "$PIXELS") pixels, on $THREADS thread(s) (perfect scaling assumed): **$(secs "$BRUTE_EST")**, 95% CI $(secs "$BRUTE_LO") to $(secs "$BRUTE_HI")."
    echo
    echo "**Check against an exact crop.** The crop $EXACT_CROP ($EXACT_N pixels) by brute force in one process: $(secs "$EXACT_S"); its pixels rendered alone add up to $(secs "$SUM_S") (ratio $(calc "%.3f" "$SUM_S / $EXACT_S"); 1 would mean a pixel rendered alone costs exactly what it costs inside a larger render, which is what the extrapolation assumes)."
    echo "On the same crop, \`shadecut compare\` of mdlc against brute: shader bounds $(rel_of "$WORK/exact-cmp-interval.txt") mean relative error (mean difference $(shift_of "$WORK/exact-cmp-interval.txt"))$(has_bounds analytic && echo ", hand-written $(rel_of "$WORK/exact-cmp-analytic.txt") ($(shift_of "$WORK/exact-cmp-analytic.txt"))")."
    echo
    echo "### The sample"
    echo
    if has_bounds analytic; then
        echo "| # | pixel | brute | rel. error shader bounds | rel. error hand-written |"
        echo "|---|---|---|---|---|"
        awk -F'\t' '{ printf "| %d | %d, %d | %.4g s | %s | %s |\n", $1 + 1, $2, $3, $4, ($7 > 0 ? sprintf("%.2f%%", 100 * $5) : "below floor"), ($10 > 0 ? sprintf("%.2f%%", 100 * $8) : "below floor") }' "$WORK/sample.tsv"
    else
        echo "| # | pixel | brute | rel. error shader bounds |"
        echo "|---|---|---|---|"
        awk -F'\t' '{ printf "| %d | %d, %d | %.4g s | %s |\n", $1 + 1, $2, $3, $4, ($7 > 0 ? sprintf("%.2f%%", 100 * $5) : "below floor") }' "$WORK/sample.tsv"
    fi
    echo "$END_MARK"
} >"$WORK/section.md"

# Into OUT: this scene's section replaced where it stands, or added at the end; the others kept.
{
    if [ -s "$OUT" ] && grep -qF "$BEGIN_MARK" "$OUT"; then
        awk -v b="$BEGIN_MARK" -v e="$END_MARK" -v f="$WORK/section.md" '
            $0 == b { while ((getline l < f) > 0) print l; skip = 1; next }
            $0 == e { skip = 0; next }
            !skip' "$OUT"
    else
        if [ -s "$OUT" ]; then cat "$OUT"; echo; else
            echo "# Table 1: multidimensional lightcuts, the paper's figures and ours"
            echo
            echo "<!-- Written by scripts/table1.sh, a section per scene; do not edit by hand. -->"
            echo
        fi
        cat "$WORK/section.md"
    fi
} >"$OUT.tmp"
mv "$OUT.tmp" "$OUT"
echo "table1.sh: wrote the $SCENE section of $OUT" >&2
