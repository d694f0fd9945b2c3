#!/usr/bin/env bash
# The Ray driver's overhead on this machine (docs/PERFORMANCE.md, "Rendering on a farm"): one
# `shadecut render --threads 2` of a scene against farm/ray_render.py on two Ray nodes of one
# CPU each, the two alternating, RUNS times each, wall times in seconds.
#
#   farm/measure-overhead.sh [SCENE] [DRIVER FLAGS...]      # default: scenes/cornell.toml
#   RUNS=5 TILES="4 8 16" farm/measure-overhead.sh        # tile counts, each in every run
#   TILES="2 256x128 default" farm/measure-overhead.sh      # WxH: --tile-size; default: the driver's
#   WARM=1 farm/measure-overhead.sh                         # jobs handed to a warm driver too
#
# The cluster's first farm job, which starts the driver's tile workers, is timed on its own
# first; the runs after it reuse those workers, as a cluster's later jobs do.
#
# The cluster runs in a network namespace with only loopback (root, or unprivileged user
# namespaces), where Ray's servers listen on 127.0.0.1 alone (see farm/tests/conftest.py).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${FARM_MEASURE_INSIDE:-}" != 1 ]; then
    if [ "$(id -u)" = 0 ]; then as_root=(); else as_root=(--map-root-user); fi
    FARM_MEASURE_INSIDE=1 exec unshare --net "${as_root[@]}" "$0" "$@"
fi
ip link set lo up

venv=${VENV:-target/farm-venv}
shadecut=${SHADECUT:-$PWD/target/release/shadecut}
runs=${RUNS:-3}
tiles=${TILES:-8}
driver=${DRIVER:-farm/ray_render.py}  # another version of the driver, to compare
scene=${1:-scenes/cornell.toml}
shift || true
work=$(mktemp -d /tmp/farm-measure-XXXX)
# HOME too: a ~/.ray/auth_token left by a local cluster (ray.init) would turn on token
# authentication in the head and not in the rest.
export PATH="$(dirname "$shadecut"):$PATH" TMPDIR="$work" HOME="$work" RAY_USAGE_STATS_ENABLED=0
port=6379
node=(--node-ip-address=127.0.0.1 --num-cpus=1 --object-store-memory=100000000 --disable-usage-stats --block)
groups=()
stop() {
    # Only this cluster's processes: the nodes' process groups and whatever names $work.
    for g in "${groups[@]}"; do kill -TERM -- "-$g" 2>/dev/null || true; done
    sleep 2
    for g in "${groups[@]}"; do kill -KILL -- "-$g" 2>/dev/null || true; done
    for p in /proc/[0-9]*; do
        if grep -qaF "$work" "$p/cmdline" 2>/dev/null; then kill -KILL "${p#/proc/}" 2>/dev/null || true; fi
    done
    rm -rf "$work"
}
trap stop EXIT
cpus() {  # waits until the cluster has $1 CPUs
    until "$venv/bin/python" -c "import ray, time; ray.init(address='127.0.0.1:$port', logging_level='ERROR', log_to_driver=False)
while ray.cluster_resources().get('CPU', 0) < $1: time.sleep(0.5)" 2>/dev/null; do
        sleep 1
    done
}
setsid "$venv/bin/ray" start --head --port=$port --temp-dir="$work" --include-dashboard=false "${node[@]}" >"$work/head.log" 2>&1 &
groups+=($!)
disown
cpus 1
setsid "$venv/bin/ray" start --address=127.0.0.1:$port "${node[@]}" >"$work/node.log" 2>&1 &
groups+=($!)
disown
cpus 2
sleep 3  # the second node's first worker starts

seconds() {
    local t0 t1
    t0=$(date +%s.%N)
    "$@" >"$work/last.log" 2>&1 || { cat "$work/last.log"; exit 1; }
    t1=$(date +%s.%N)
    awk "BEGIN { printf \"%.2f\", $t1 - $t0 }"
}
report() {  # $farm against $one, and whether the pixels are the one render's
    local same
    same=$("$venv/bin/python" -c "import sys; sys.path.insert(0, 'farm/tests'); from conftest import exr_pixels as p; print('the same pixel bits' if p(sys.argv[1]) == p(sys.argv[2]) else 'DIFFERENT PIXELS')" "$work/one.exr" "$work/farm.exr")
    echo "$1: $farm s, $(awk "BEGIN { printf \"%.2f\", $farm / $one }")x ($same; driver: $(tail -1 "$work/last.log"))"
}
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
# The cluster's first job starts the tile workers that later jobs reuse (--keep-workers).
first=${tiles%% *}
split() { case $1 in default) ;; *x*) echo --tile-size "$1";; *) echo --tiles "$1";; esac; }
warm=${WARM:-0}
if [ "$warm" = 1 ]; then
    # A warm driver (farm/ray_render.py --serve): Python and Ray's import paid once.
    sock="$work/farm.sock"
    setsid "$venv/bin/python" "$driver" --serve "$sock" --address 127.0.0.1:$port >"$work/warm.log" 2>&1 &
    groups+=($!)
    disown
    until grep -q "listening on" "$work/warm.log"; do sleep 0.2; done
fi
cold=$(seconds "$venv/bin/python" "$driver" "$scene" --address 127.0.0.1:$port $(split "$first") -o "$work/farm.exr" "$@")
echo "first farm job on the cluster (starts the tile workers), $first tiles: $cold s (driver: $(tail -1 "$work/last.log"))"
for run in $(seq "$runs"); do
    one=$(seconds "$shadecut" render "$scene" --threads 2 --quiet -o "$work/one.exr" "$@")
    echo "run $run: one render --threads 2: $one s"
    for count in $tiles; do
        farm=$(seconds "$venv/bin/python" "$driver" "$scene" --address 127.0.0.1:$port $(split "$count") -o "$work/farm.exr" "$@")
        report "run $run: farm, 2 nodes x 1 CPU, $count tiles"
        if [ "$warm" = 1 ]; then
            farm=$(seconds "$venv/bin/python" "$driver" "$scene" --server "$sock" $(split "$count") -o "$work/farm.exr" "$@")
            report "run $run: farm by the warm driver, $count tiles"
        fi
    done
done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
