#!/usr/bin/env python3
"""Look development latency (docs/PERFORMANCE.md): time from saving a shader, and from a
parameter edit, to the first updated image of `shadecut look`, on the Cornell box at 256x256
(first pass 1 spp), on 2 threads. Standard library only.

    cargo build --release && python3 benches/look_latency.py [ROUNDS]

For a shader save it prints the total (the save to the image's publication, seen by polling
the status every millisecond), and its parts from the look loop's own reload line: compile
(recompiling the shader and rebuilding the scene with it) and the first pass; the rest is the
watch latency (inotify, the 10 ms debounce, the loop taking the change: a change interrupts the pass under way).
"""

import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ROUNDS = int(sys.argv[1]) if len(sys.argv) > 1 else 10


def status(base):
    with urllib.request.urlopen(base + "status") as r:
        return json.load(r)


def wait(base, pred, timeout=30):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        s = status(base)
        if pred(s):
            return s
        time.sleep(0.001)
    raise SystemExit("timed out")


def main():
    work = tempfile.mkdtemp(prefix="look-latency-")
    shader = os.path.join(work, "diffuse.sl")
    shutil.copy(os.path.join(ROOT, "shaders", "diffuse.sl"), shader)
    scene = open(os.path.join(ROOT, "scenes", "cornell.toml")).read().replace("../shaders/diffuse.sl", "diffuse.sl")
    open(os.path.join(work, "cornell.toml"), "w").write(scene)
    exe = os.path.join(ROOT, "target", "release", "shadecut")
    look = subprocess.Popen([exe, "look", "cornell.toml", "--port", "0", "--threads", "2"], cwd=work, stdout=subprocess.PIPE, text=True)
    try:
        base = re.search(r"http://\S+", look.stdout.readline()).group(0)
        original = open(shader).read()
        saves, compiles, firsts, params = [], [], [], []
        for k in range(ROUNDS):
            wait(base, lambda s: s["pass"] >= 1)
            time.sleep(0.3)
            before = status(base)["reloads"]
            text = original.replace("/ PI;", "/ PI * %.3f;" % (0.5 + 0.05 * k))
            temp = shader + ".saving"
            open(temp, "w").write(text)
            t0 = time.monotonic()
            os.rename(temp, shader)
            wait(base, lambda s: s["reloads"] > before and s["pass"] == 1 and s["first_pass_ms"] > 0)
            saves.append((time.monotonic() - t0) * 1e3)
            line = look.stdout.readline()
            m = re.search(r"compiled \d+, ([\d.]+) ms; first pass ([\d.]+) ms", line)
            compiles.append(float(m.group(1)))
            firsts.append(float(m.group(2)) - float(m.group(1)))
            time.sleep(0.3)
            v = status(base)["version"]
            body = json.dumps({"material": "white", "param": "Kd", "value": [0.2 + 0.05 * k, 0.5, 0.5]}).encode()
            t0 = time.monotonic()
            urllib.request.urlopen(urllib.request.Request(base + "param", data=body, method="POST")).read()
            wait(base, lambda s: s["version"] > v and s["pass"] == 1)
            params.append((time.monotonic() - t0) * 1e3)
            look.stdout.readline()
        med = statistics.median
        print(f"shader save -> first image: median {med(saves):.1f} ms (min {min(saves):.1f}, max {max(saves):.1f}) over {ROUNDS}")
        print(f"  compile {med(compiles):.1f} ms, first pass {med(firsts):.1f} ms, watch and the rest {med(saves) - med(compiles) - med(firsts):.1f} ms")
        print(f"parameter edit -> first image: median {med(params):.1f} ms (min {min(params):.1f}, max {max(params):.1f})")
    finally:
        look.terminate()
        look.wait()
        shutil.rmtree(work)


main()
