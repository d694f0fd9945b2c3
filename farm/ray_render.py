#!/usr/bin/env python3
"""Renders a shadecut scene on a Ray cluster.

The frame is split into crops; each crop is one Ray task that runs `shadecut render --crop`
on whichever node Ray picks. The scene's input files travel with the task and the crop's EXR
comes back through Ray's object store, so the nodes share no disk. The driver joins the crops
with `shadecut merge`; the result has the bits of one whole-frame render (shadecut seeds each
pixel, never a tile or a thread).

    python farm/ray_render.py SCENE.toml -o OUT.exr [--tiles N | --tile-size WxH]
        [--frames SPEC] [--address ADDR] [any `shadecut render` flag]

Ray retries a tile whose worker process or node dies (--retries). A tile whose render fails
stops the job with the tile and its error named, and no output is written for its frame.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import os
import re
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import ray
from tqdm import tqdm

# Flags the driver sets itself on each tile's command line.
DRIVER_OWNED_FLAGS = ("--crop", "--stats", "--threads", "--list-inputs", "--output", "-o")


@dataclass(frozen=True)
class Tile:
    index: int
    x0: int
    y0: int
    x1: int
    y1: int

    @property
    def crop(self) -> str:
        return f"{self.x0},{self.y0},{self.x1},{self.y1}"

    def __str__(self) -> str:
        return f"tile {self.index} (crop {self.crop})"


def split_evenly(length: int, parts: int) -> list[int]:
    """Edges of `parts` spans of `length` pixels whose sizes differ by at most one."""
    return [k * length // parts for k in range(parts + 1)]


def grid_for(count: int) -> tuple[int, int]:
    """Columns and rows of `count` tiles, as near square as `count`'s divisors allow."""
    rows = max(d for d in range(1, math.isqrt(count) + 1) if count % d == 0)
    return count // rows, rows


def make_tiles(width: int, height: int, tiles: int | None, tile_size: tuple[int, int] | None) -> list[Tile]:
    if tile_size is not None:
        columns, rows = math.ceil(width / tile_size[0]), math.ceil(height / tile_size[1])
        xs = [min(k * tile_size[0], width) for k in range(columns + 1)]
        ys = [min(k * tile_size[1], height) for k in range(rows + 1)]
    else:
        columns, rows = grid_for(tiles or 1)
        if columns > width or rows > height:
            raise SystemExit(f"error: {tiles} tiles ({columns}x{rows}) do not fit a {width}x{height} image")
        xs, ys = split_evenly(width, columns), split_evenly(height, rows)
    cells = [(xs[c], ys[r], xs[c + 1], ys[r + 1]) for r in range(rows) for c in range(columns)]
    return [Tile(k, *cell) for k, cell in enumerate(cells)]


FRAME_RANGE = re.compile(r"(\d+)(?:-(\d+)(?:x(\d+))?)?")


def parse_frames(spec: str) -> list[int]:
    """`1-10`, `1-10x2` (every second), `1,5,7` and their comma-separated mixes (OpenCue's)."""
    frames: list[int] = []
    for part in spec.split(","):
        found = FRAME_RANGE.fullmatch(part.strip())
        if found is None:
            raise SystemExit(f"error: --frames {spec}: `{part}` is not N, N-M or N-MxS")
        first, last, step = int(found[1]), int(found[2] or found[1]), int(found[3] or 1)
        if step < 1 or last < first:
            raise SystemExit(f"error: --frames {spec}: `{part}` is empty")
        frames.extend(range(first, last + 1, step))
    return frames


def parse_size(text: str) -> tuple[int, int]:
    w, _, h = text.partition("x")
    if not (w.isdigit() and h.isdigit() and int(w) > 0 and int(h) > 0):
        raise argparse.ArgumentTypeError(f"`{text}`: expected WxH, e.g. 64x64")
    return int(w), int(h)


FRAME_FIELD = re.compile(r"\{frame(?::([^}]*))?\}")


def for_frame(args: list[str], frame: int | None) -> list[str]:
    """`{frame}` (or `{frame:04d}`, any format spec) in an argument becomes the frame number;
    other braces stay (a `--set` value may be a TOML inline table)."""
    if frame is None:
        return args
    return [FRAME_FIELD.sub(lambda m: format(frame, m.group(1) or ""), a) for a in args]


@dataclass
class SceneBundle:
    """The files a scene reads, by path under their common folder, and where the scene is."""

    files: dict[str, bytes]
    scene: str
    width: int
    height: int


def bundle_scene(shadecut: str, scene: Path, render_args: list[str]) -> SceneBundle:
    listing = subprocess.run([shadecut, "render", str(scene), "--list-inputs", *render_args], capture_output=True, text=True)
    if listing.returncode != 0:
        raise SystemExit(f"error: {scene}: {listing.stderr.strip()}")
    described = json.loads(listing.stdout)
    inputs = [Path(p).resolve() for p in described["inputs"]]
    # Relative paths in the scene and its shaders keep working under the common folder.
    root = Path(os.path.commonpath([p.parent for p in inputs]))
    files = {str(p.relative_to(root)): p.read_bytes() for p in inputs}
    return SceneBundle(files, str(inputs[0].relative_to(root)), described["width"], described["height"])


def kill_with_parent() -> None:
    """In the render's child process: die with the Ray worker, so a killed worker leaves no
    orphaned render using the CPU its retry needs (Linux's PR_SET_PDEATHSIG)."""
    PR_SET_PDEATHSIG = 1
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


class TileFailed(Exception):
    pass


@ray.remote(num_cpus=1)
def render_tile(bundle: SceneBundle, binary: bytes | None, render_args: list[str], crop: str, threads: int) -> bytes:
    """Renders one crop in a private folder on this node and returns its EXR's bytes."""
    with tempfile.TemporaryDirectory(prefix="shadecut-tile-") as work_dir:
        work = Path(work_dir)
        for name, data in bundle.files.items():
            (work / "in" / name).parent.mkdir(parents=True, exist_ok=True)
            (work / "in" / name).write_bytes(data)
        if binary is not None:
            shadecut = work / "shadecut"
            shadecut.write_bytes(binary)
            shadecut.chmod(stat.S_IRWXU)
        else:
            found = shutil.which("shadecut")
            if found is None:
                raise TileFailed(f"no shadecut on the PATH of node {ray.util.get_node_ip_address()} (install it there, or pass --ship-binary)")
            shadecut = Path(found)
        out = work / "tile.exr"
        command = [str(shadecut), "render", str(work / "in" / bundle.scene), "--crop", crop, "-o", str(out), "--threads", str(threads), "--quiet", *render_args]
        run = subprocess.run(command, capture_output=True, text=True, preexec_fn=kill_with_parent if sys.platform == "linux" else None)
        if run.returncode != 0:
            raise TileFailed(f"shadecut render exited with {run.returncode}: {run.stderr.strip()}")
        return out.read_bytes()


def merge(shadecut: str, crops: list[bytes], output: Path) -> None:
    output.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="shadecut-merge-") as work:
        paths = [Path(work) / f"tile{k}.exr" for k in range(len(crops))]
        for path, data in zip(paths, crops):
            path.write_bytes(data)
        merged = subprocess.run([shadecut, "merge", *map(str, paths), "-o", str(output)], capture_output=True, text=True)
        if merged.returncode != 0:
            raise SystemExit(f"error: shadecut merge for {output}: {merged.stderr.strip()}")


def parse_args(argv: list[str]) -> tuple[argparse.Namespace, list[str]]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog="Other flags go to every tile's `shadecut render` (e.g. --spp 16, --set render.width=64).")
    parser.add_argument("scene", type=Path)
    parser.add_argument("-o", "--output", required=True, help="the merged EXR; with --frames it must hold {frame}, e.g. out/shot.{frame:04d}.exr")
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--tiles", type=int, help="number of crops (default: the cluster's CPUs / --cpus-per-tile)")
    size.add_argument("--tile-size", type=parse_size, metavar="WxH")
    parser.add_argument("--frames", help="a sequence, e.g. 1-24, 1-24x2, 1,5,9: `{frame}` in -o and in the render flags is the frame number")
    parser.add_argument("--address", help="an existing Ray cluster (e.g. 10.0.0.5:6379, or auto); default: RAY_ADDRESS, else a cluster started on this machine")
    parser.add_argument("--cpus-per-tile", type=int, default=1, help="CPUs Ray reserves for a tile, and its render threads")
    parser.add_argument("--retries", type=int, default=3, help="times Ray reruns a tile whose worker or node dies")
    parser.add_argument("--shadecut", default=os.environ.get("SHADECUT") or shutil.which("shadecut") or "shadecut", help="the driver's shadecut (listing and merge)")
    parser.add_argument("--ship-binary", action="store_true", help="send the driver's shadecut to the nodes instead of using the one on their PATH")
    args, render_args = parser.parse_known_args(argv)
    for flag in render_args:
        if flag.split("=")[0] in DRIVER_OWNED_FLAGS:
            parser.error(f"{flag} is set by the driver for each tile")
    frames = parse_frames(args.frames) if args.frames else [None]
    if len(frames) > 1 and "{frame" not in args.output:
        parser.error("with several --frames, -o must hold {frame} so that each frame has its own file")
    if args.tiles is not None and args.tiles < 1:
        parser.error("--tiles must be at least 1")
    args.frame_list = frames
    return args, render_args


def main(argv: list[str]) -> int:
    args, render_args = parse_args(argv)
    ray.init(address=args.address, logging_level="ERROR", log_to_driver=False)
    try:
        code = run_job(args, render_args)
    except BaseException:
        ray.shutdown()
        raise
    if code == 0 and (args.address or os.environ.get("RAY_ADDRESS")):
        # Every output is written: leave an existing cluster without Ray's graceful
        # disconnect, which costs about 0.3 s a job (docs/PERFORMANCE.md). The raylet ends the
        # job and its workers when the driver's connection closes, as it does when a driver
        # dies. A cluster this driver started itself is stopped by `ray.shutdown` below.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)
    ray.shutdown()
    return code


def run_job(args: argparse.Namespace, render_args: list[str]) -> int:
    tiles_default = max(1, int(ray.cluster_resources().get("CPU", 1)) // args.cpus_per_tile)
    binary = ray.put(Path(args.shadecut).read_bytes()) if args.ship_binary else None
    # SPREAD starts tiles on every node at once. The default fills the driver's node first and
    # sends a tile to another only once it is full, after which that node starts its worker:
    # the second node began 1.1 s after the first in a two-tile job (docs/PERFORMANCE.md).
    task = render_tile.options(num_cpus=args.cpus_per_tile, max_retries=args.retries, scheduling_strategy="SPREAD")
    # Every frame's tiles are submitted at once, so that the cluster never waits on a merge.
    pending: dict[ray.ObjectRef, tuple[int, Tile]] = {}
    frames: list[tuple[Path, list[Tile], dict[int, bytes]]] = []
    for number, frame in enumerate(args.frame_list):
        frame_args = for_frame(render_args, frame)
        bundle = bundle_scene(args.shadecut, args.scene, frame_args)
        tiles = make_tiles(bundle.width, bundle.height, args.tiles or (None if args.tile_size else tiles_default), args.tile_size)
        bundle_ref = ray.put(bundle)
        for tile in tiles:
            pending[task.remote(bundle_ref, binary, frame_args, tile.crop, args.cpus_per_tile)] = (number, tile)
        frames.append((Path(for_frame([args.output], frame)[0]), tiles, {}))
    started = time.monotonic()
    with tqdm(total=len(pending), unit="tile", desc="tiles", file=sys.stderr) as progress:
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            number, tile = pending.pop(done[0])
            try:
                crop = ray.get(done[0])
            except (ray.exceptions.RayError, TileFailed) as error:
                for ref in pending:
                    ray.cancel(ref, force=True)
                progress.close()
                frame = "" if args.frame_list == [None] else f"frame {args.frame_list[number]}, "
                print(f"error: {frame}{tile} failed: {describe(error)}", file=sys.stderr)
                return 1
            output, tiles, crops = frames[number]
            crops[tile.index] = crop
            progress.update(1)
            if len(crops) == len(tiles):
                merge(args.shadecut, [crops[k] for k in range(len(tiles))], output)
                crops.clear()
    print(f"wrote {', '.join(str(f[0]) for f in frames)} ({sum(len(f[1]) for f in frames)} tiles in {time.monotonic() - started:.2f} s)")
    return 0


def describe(error: Exception) -> str:
    """The tile's own message, without Ray's traceback around it."""
    cause = getattr(error, "cause", None)
    if isinstance(cause, TileFailed):
        return str(cause)
    return str(error).strip().splitlines()[-1] if str(error).strip() else type(error).__name__


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
