#!/usr/bin/env python3
"""Renders a shadecut scene on a Ray cluster.

The frame is split into crops; each crop is one Ray task that runs `shadecut render --crop`
on a node of the cluster. The scene's input files travel with the task and the crop's EXR
comes back through Ray's object store, so the nodes share no disk. The driver joins the crops
with `shadecut merge`; the result has the bits of one whole-frame render (shadecut seeds each
pixel, never a tile or a thread).

    python farm/ray_render.py SCENE.toml -o OUT.exr [--tiles N | --tile-size WxH]
        [--frames SPEC] [--address ADDR] [--keep-workers SECONDS] [any `shadecut render` flag]

The tiles run on tile workers kept on the cluster between jobs: one Ray actor per
--cpus-per-tile CPUs of each node, detached and named in the namespace "shadecut" by this
driver's version, each holding its CPUs, that end after --keep-workers seconds without a tile.
A later job finds them running, so it does not wait for Ray to start worker processes
(docs/PERFORMANCE.md). With --keep-workers 0 the tiles are plain Ray tasks instead.

Ray retries a tile whose worker process or node dies (--retries). A tile whose render fails
stops the job with the tile and its error named, and no output is written for its frame.
"""

from __future__ import annotations

import argparse
import collections
import ctypes
import hashlib
import json
import math
import os
import re
import select
import shutil
import signal
import socket
import stat
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

# Ray is imported by main() once the first frame's input listing has started (importing it
# takes 0.4-0.8 s), and tqdm by the job (0.1 s): the pure parts of this file, and a client of
# a warm driver, import without them.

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


TRACE = bool(os.environ.get("SHADECUT_FARM_TRACE"))
T0 = time.monotonic()


def trace(what: str) -> None:
    """With SHADECUT_FARM_TRACE=1: a stamp on stderr, seconds since the driver started."""
    if TRACE:
        print(f"[farm {time.monotonic() - T0:6.3f}] {what}", file=sys.stderr, flush=True)


@dataclass
class SceneBundle:
    """The files a scene reads, by path under their common folder, and where the scene is."""

    files: dict[str, bytes]
    scene: str
    width: int
    height: int

    def digest(self) -> str:
        h = hashlib.sha256(self.scene.encode())
        for name in sorted(self.files):
            h.update(b"\0" + name.encode() + b"\0" + hashlib.sha256(self.files[name]).digest())
        return h.hexdigest()[:20]


class Listing:
    """`shadecut render --list-inputs` of one frame, started as soon as its arguments are
    known, so that it runs while the driver imports Ray."""

    def __init__(self, shadecut: str, scene: Path, render_args: list[str]) -> None:
        self.scene = scene
        self.process = subprocess.Popen([shadecut, "render", str(scene), "--list-inputs", *render_args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def bundle(self) -> SceneBundle:
        out, err = self.process.communicate()
        if self.process.returncode != 0:
            raise SystemExit(f"error: {self.scene}: {err.strip()}")
        described = json.loads(out)
        inputs = [Path(p).resolve() for p in described["inputs"]]
        # Relative paths in the scene and its shaders keep working under the common folder.
        root = Path(os.path.commonpath([p.parent for p in inputs]))
        files = {str(p.relative_to(root)): p.read_bytes() for p in inputs}
        return SceneBundle(files, str(inputs[0].relative_to(root)), described["width"], described["height"])


def bundle_scene(shadecut: str, scene: Path, render_args: list[str]) -> SceneBundle:
    return Listing(shadecut, scene, render_args).bundle()


def kill_with_parent() -> None:
    """In the render's child process: die with the Ray worker, so a killed worker leaves no
    orphaned render using the CPU its retry needs (Linux's PR_SET_PDEATHSIG)."""
    PR_SET_PDEATHSIG = 1
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


class TileFailed(Exception):
    pass


# What a tile is sent: the bundle and the binary each as the object itself, or, when large, in
# a list holding its object ref (Ray resolves an argument that is a ref before the call, and
# leaves a ref inside a list alone), with a digest by which a tile worker keeps what it was sent.
Payload = tuple[str, object]


def fetch(payload: Payload):
    import ray

    digest, value = payload
    if isinstance(value, list):
        return ray.get(value[0])
    return value


def place_inputs(folder: Path, bundle: SceneBundle) -> None:
    for name, data in bundle.files.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(data)


def place_binary(folder: Path, binary: bytes) -> Path:
    shadecut = folder / "shadecut"
    shadecut.write_bytes(binary)
    shadecut.chmod(stat.S_IRWXU)
    return shadecut


def shadecut_on_path() -> Path:
    import ray

    found = shutil.which("shadecut")
    if found is None:
        raise TileFailed(f"no shadecut on the PATH of node {ray.util.get_node_ip_address()} (install it there, or pass --ship-binary)")
    return Path(found)


def run_render(shadecut: Path, scene: Path, render_args: list[str], crop: str, threads: int, canceled=None) -> bytes:
    """Runs one crop's `shadecut render` in a private folder (named shadecut-tile-*) and returns
    its EXR's bytes. `canceled`, polled while it runs, ends the render early when true."""
    with tempfile.TemporaryDirectory(prefix="shadecut-tile-") as work_dir:
        work = Path(work_dir)
        out = work / "tile.exr"
        command = [str(shadecut), "render", str(scene), "--crop", crop, "-o", str(out), "--threads", str(threads), "--quiet", *render_args]
        with open(work / "stderr", "w+b") as errors:
            render = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=errors, preexec_fn=kill_with_parent if sys.platform == "linux" else None)
            try:
                wait_for(render, canceled)
            finally:
                if render.poll() is None:
                    render.kill()
                    render.wait()
            errors.seek(0)
            message = errors.read().decode(errors="replace").strip()
        if render.returncode != 0:
            raise TileFailed(f"shadecut render exited with {render.returncode}: {message}")
        return out.read_bytes()


def wait_for(process: subprocess.Popen, canceled) -> None:
    if canceled is None or not hasattr(os, "pidfd_open"):
        process.wait()
        return
    pidfd = os.pidfd_open(process.pid)
    try:
        # The pidfd is readable the moment the render exits (Popen.wait with a timeout sleeps
        # in steps of up to 50 ms).
        while not select.select([pidfd], [], [], 0.1)[0]:
            if canceled():
                raise TileFailed("canceled")
    finally:
        os.close(pidfd)
    process.wait()


def render_tile(bundle: SceneBundle, binary: bytes | None, render_args: list[str], crop: str, threads: int) -> bytes:
    """The Ray task of one crop (with --keep-workers 0): everything in a private folder."""
    with tempfile.TemporaryDirectory(prefix="shadecut-tile-") as work_dir:
        work = Path(work_dir)
        place_inputs(work / "in", bundle)
        shadecut = place_binary(work, binary) if binary is not None else shadecut_on_path()
        return run_render(shadecut, work / "in" / bundle.scene, render_args, crop, threads)


POOL_NAMESPACE = "shadecut"
POOL_PREFIX = "tile-worker-"
CACHED_INPUTS = 8  # scene bundles a tile worker keeps on disk
CACHED_BINARIES = 2


def pool_version(cpus_per_tile: int) -> str:
    """The key in a tile worker's name: a worker started by another version of this file, Ray
    or Python, or with other CPUs a tile, has another name and is never used by this one."""
    import ray

    h = hashlib.sha256(Path(__file__).read_bytes())
    h.update(f"{ray.__version__} {sys.version} {cpus_per_tile}".encode())
    return h.hexdigest()[:16]


class TileWorker:
    """A tile worker: a Ray actor on one node, kept between jobs, holding the CPUs of one tile,
    that runs one tile at a time. It keeps the last scene bundles and shipped binaries it was
    sent on disk, and ends itself after `keep` seconds without a tile."""

    def __init__(self, keep: float) -> None:
        self.keep = keep
        self.cache = Path(tempfile.mkdtemp(prefix="shadecut-tile-cache-"))
        self.kept: dict[str, collections.OrderedDict[str, Path]] = {"inputs": collections.OrderedDict(), "binary": collections.OrderedDict()}
        self.last_tile = time.monotonic()
        self.busy = False
        self.retiring = False
        self.lock = threading.Lock()
        threading.Thread(target=self._retire_when_idle, daemon=True).start()

    def ready(self) -> int:
        return os.getpid()

    def render(self, bundle: Payload, scene: str, binary: Payload | None, render_args: list[str], crop: str, threads: int, keep: float) -> bytes:
        import ray

        with self.lock:
            if self.retiring:
                # Ending itself as the tile came: the tile fails with the worker, as with a
                # worker that dies, and the driver sends it to another.
                threading.Event().wait()
            self.busy = True
        self.keep = keep  # the latest job's --keep-workers
        try:
            folder = self._keep("inputs", bundle, CACHED_INPUTS, place_inputs)
            if binary is not None:
                shadecut = self._keep("binary", binary, CACHED_BINARIES, place_binary) / "shadecut"
            else:
                shadecut = shadecut_on_path()
            return run_render(shadecut, folder / scene, render_args, crop, threads, ray.get_runtime_context().is_canceled)
        finally:
            self.busy = False
            self.last_tile = time.monotonic()

    def _keep(self, kind: str, payload: Payload, most: int, place) -> Path:
        digest = payload[0]
        kept = self.kept[kind]
        if digest in kept:
            kept.move_to_end(digest)
            return kept[digest]
        folder = self.cache / kind / digest
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir(parents=True)
        value = fetch(payload)
        place(folder, value)
        kept[digest] = folder
        while len(kept) > most:
            shutil.rmtree(kept.popitem(last=False)[1], ignore_errors=True)
        return folder

    def _retire_when_idle(self) -> None:
        import ray

        while True:
            time.sleep(min(5.0, max(0.5, self.keep / 4)))
            with self.lock:
                self.retiring = not self.busy and time.monotonic() - self.last_tile > self.keep
            if self.retiring:
                shutil.rmtree(self.cache, ignore_errors=True)
                # A kill without restart: `retire` called by the worker on itself hangs (its
                # `exit_actor` waits for the reply of the very call it is in).
                ray.kill(ray.get_runtime_context().current_actor, no_restart=True)
                return

    def retire(self) -> None:
        """Ends this worker once its current tile is done (a later driver's request, for
        another version of this file or --keep-workers 0)."""
        import ray

        shutil.rmtree(self.cache, ignore_errors=True)
        ray.actor.exit_actor()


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
    size.add_argument("--tiles", type=int, help="number of crops (default: twice the cluster's CPUs / --cpus-per-tile)")
    size.add_argument("--tile-size", type=parse_size, metavar="WxH")
    parser.add_argument("--frames", help="a sequence, e.g. 1-24, 1-24x2, 1,5,9: `{frame}` in -o and in the render flags is the frame number")
    parser.add_argument("--address", help="an existing Ray cluster (e.g. 10.0.0.5:6379, or auto); default: RAY_ADDRESS, else a cluster started on this machine")
    parser.add_argument("--cpus-per-tile", type=int, default=1, help="CPUs Ray reserves for a tile, and its render threads")
    parser.add_argument("--retries", type=int, default=3, help="times Ray reruns a tile whose worker or node dies")
    parser.add_argument("--keep-workers", type=float, default=300, metavar="SECONDS", help="tile workers (one per --cpus-per-tile CPUs of each node, holding them) stay this long after their last tile for the next job (default 300); 0: end them and run the tiles as plain Ray tasks")
    parser.add_argument("--shadecut", default=os.environ.get("SHADECUT") or shutil.which("shadecut") or "shadecut", help="the driver's shadecut (listing and merge)")
    parser.add_argument("--server", metavar="SOCKET", help=f"hand the job to a warm driver listening there (`--serve SOCKET`; default: {SERVER_ENV})")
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
    if args.keep_workers < 0:
        parser.error("--keep-workers must be 0 or more")
    args.frame_list = frames
    return args, render_args


def main(argv: list[str]) -> int:
    if "--serve" in argv:
        return serve(argv)
    server, argv = server_of(argv)
    if server is not None:
        return submit(server, argv)
    args, render_args = parse_args(argv)
    first_listing = Listing(args.shadecut, args.scene, for_frame(render_args, args.frame_list[0]))
    trace("listing started")
    ray = import_ray()
    trace("ray imported")
    ray.init(address=args.address, logging_level="ERROR", log_to_driver=False)
    trace("connected")
    job = Job(args, render_args, first_listing)
    try:
        code = job.run()
    except BaseException:
        job.cancel()
        ray.shutdown()
        raise
    if code == 0 and (args.address or os.environ.get("RAY_ADDRESS")):
        # Every output is written: leave an existing cluster without Ray's graceful
        # disconnect, which costs about 0.3 s a job (docs/PERFORMANCE.md). The raylet ends the
        # job and its workers when the driver's connection closes, as it does when a driver
        # dies. A cluster this driver started itself is stopped by `ray.shutdown` below.
        trace("exit")
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)
    ray.shutdown()
    return code


def import_ray():
    # Ray registers serializers for pydantic models whenever pydantic can be imported, and so
    # imports it at the driver's first call: 0.3 s a job where it is installed (ray[default]
    # and openjd-cli pull it in; docs/PERFORMANCE.md). The driver sends no pydantic model, so
    # it hides pydantic from Ray, which then takes it as not installed.
    if "pydantic" not in sys.modules:
        sys.modules["pydantic"] = None
    import ray

    return ray


# --- the warm driver: one driver process kept running, handed jobs over a Unix socket ---
#
# Starting Python and importing Ray cost 0.3-0.8 s a job, before any tile runs; on a frame of a
# few seconds that alone is more than the farm's other costs (docs/PERFORMANCE.md). A warm
# driver (`--serve SOCKET`) imports Ray and connects once; `--server SOCKET` (or
# SHADECUT_FARM_SERVER) makes this file a client that imports neither Ray nor tqdm, sends its
# command line, working folder and shadecut's location, and relays the job's output and exit
# code. Ray still places every tile: the warm driver is the same driver, run once for many
# jobs, one job at a time in the order they connect. Client and warm driver share a
# filesystem (the scene is read and the output written by the warm driver, as by a driver).

SERVER_ENV = "SHADECUT_FARM_SERVER"
# What of the client's environment a job sees: where shadecut is (the --shadecut default).
FORWARDED_ENV = ("SHADECUT", "PATH")


def server_of(argv: list[str]) -> tuple[str | None, list[str]]:
    """The warm driver's socket from `--server PATH` (or `--server=PATH`) or the environment,
    and the command line without the flag."""
    server = os.environ.get(SERVER_ENV) or None
    rest: list[str] = []
    k = 0
    while k < len(argv):
        if argv[k] == "--server" and k + 1 < len(argv):
            server = argv[k + 1]
            k += 2
            continue
        if argv[k].startswith("--server="):
            server = argv[k].split("=", 1)[1]
        else:
            rest.append(argv[k])
        k += 1
    return server, rest


def send_line(connection: socket.socket, message: dict) -> None:
    connection.sendall(json.dumps(message).encode() + b"\n")


def submit(server: str, argv: list[str]) -> int:
    """The client: the job's output as it comes, and its exit code."""
    connection = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        connection.connect(server)
    except OSError as error:
        print(f"error: no warm farm driver at {server} ({error.strerror}): start one with `python farm/ray_render.py --serve {server}`, or unset {SERVER_ENV}", file=sys.stderr)
        return 2
    with connection:
        env = {k: os.environ[k] for k in FORWARDED_ENV if k in os.environ}
        send_line(connection, {"argv": argv, "cwd": os.getcwd(), "env": env, "isatty": sys.stderr.isatty()})
        for line in connection.makefile("r", encoding="utf-8"):
            message = json.loads(line)
            if "exit" in message:
                return int(message["exit"])
            stream = sys.stdout if "out" in message else sys.stderr
            stream.write(message.get("out", message.get("err", "")))
            stream.flush()
    print(f"error: the warm farm driver at {server} closed the connection before the job ended", file=sys.stderr)
    return 1


class Relay:
    """A job's stdout or stderr in the warm driver: text sent to the client as it is written."""

    def __init__(self, connection: socket.socket, stream: str, isatty: bool) -> None:
        self.connection, self.stream, self.tty = connection, stream, isatty
        self.lock = threading.Lock()

    def write(self, text: str) -> int:
        if text and self.connection is not None:
            with self.lock:
                try:
                    send_line(self.connection, {self.stream: text})
                except OSError:
                    self.connection = None  # the client is gone: its watcher ends the job
        return len(text)

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return self.tty


def serve(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description="A warm farm driver: imports Ray and connects once, then runs the jobs that `ray_render.py --server SOCKET ...` sends it, one at a time.")
    parser.add_argument("--serve", required=True, metavar="SOCKET", help="the Unix socket to listen on (made readable by this user only)")
    parser.add_argument("--address", help="the Ray cluster (default: RAY_ADDRESS, else a cluster started on this machine)")
    args = parser.parse_args(argv)
    path = Path(args.serve)
    probe = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        probe.connect(str(path))
        raise SystemExit(f"error: a warm farm driver already listens on {path}")
    except (FileNotFoundError, ConnectionRefusedError):
        path.unlink(missing_ok=True)  # left by a driver that died
    finally:
        probe.close()
    ray = import_ray()
    ray.init(address=args.address, logging_level="ERROR", log_to_driver=False)
    import tqdm  # noqa: F401  (paid once, not by every job)

    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    old_mask = os.umask(0o177)
    try:
        listener.bind(str(path))
    finally:
        os.umask(old_mask)
    listener.listen()
    signal.signal(signal.SIGTERM, stop_serving)
    print(f"warm farm driver: listening on {path}", flush=True)
    try:
        while True:
            connection, _ = listener.accept()
            with connection:
                serve_one(connection)
    except (KeyboardInterrupt, Stopped):
        return 0
    finally:
        listener.close()
        path.unlink(missing_ok=True)
        ray.shutdown()


class Stopped(BaseException):
    """SIGTERM in the warm driver: not a job's exit, so no job's handler takes it."""


def stop_serving(*_) -> None:
    raise Stopped


def serve_one(connection: socket.socket) -> None:
    """One client's job, with its output relayed; a client that goes away cancels its job
    (a KeyboardInterrupt in the main thread, as a Ctrl-C in a driver of its own would be)."""
    reader = connection.makefile("r", encoding="utf-8")
    try:
        request = json.loads(reader.readline())
        argv, cwd, env = list(request["argv"]), request["cwd"], dict(request["env"])
    except (ValueError, KeyError, TypeError):
        return
    out, err = Relay(connection, "out", False), Relay(connection, "err", bool(request.get("isatty")))
    saved = sys.stdout, sys.stderr, os.getcwd(), {k: os.environ.get(k) for k in FORWARDED_ENV}
    state = {"running": True, "client gone": False}
    guard = threading.Lock()

    def watch() -> None:
        # The client sends nothing more: an end of stream is the client gone.
        try:
            connection.recv(1)
        except OSError:
            pass
        with guard:
            if state["running"]:
                import _thread

                state["client gone"] = True
                _thread.interrupt_main()

    threading.Thread(target=watch, daemon=True).start()
    code: int = 1
    global T0
    T0 = time.monotonic()  # the job's stamps count from its start
    try:
        sys.stdout, sys.stderr = out, err
        os.chdir(cwd)
        for key in FORWARDED_ENV:
            if key in env:
                os.environ[key] = env[key]
            else:
                os.environ.pop(key, None)
        code = run_job(argv)
    except SystemExit as exit:
        if isinstance(exit.code, str):
            print(exit.code, file=err)
        code = exit.code if isinstance(exit.code, int) else 1
    except KeyboardInterrupt:
        if not state["client gone"]:
            raise  # Ctrl-C on the warm driver itself: it stops
        code = 130
    except Exception:
        import traceback

        traceback.print_exc(file=err)
        code = 1
    finally:
        with guard:
            state["running"] = False
        sys.stdout, sys.stderr = saved[0], saved[1]
        os.chdir(saved[2])
        for key, value in saved[3].items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
    try:
        send_line(connection, {"exit": code})
    except OSError:
        pass


def run_job(argv: list[str]) -> int:
    """One job in the warm driver, on its connection to Ray."""
    args, render_args = parse_args(argv)
    if args.address:
        raise SystemExit("error: --address is the warm driver's (`--serve SOCKET --address ADDR`), not a job's")
    job = Job(args, render_args, Listing(args.shadecut, args.scene, for_frame(render_args, args.frame_list[0])))
    try:
        return job.run()
    except BaseException:
        job.cancel()
        raise


TILES_PER_WORKER = 2  # the default --tiles: this many for each tile's CPUs of the cluster
SMALL_OBJECT = 64 * 1024  # sent inside the call; larger ones once through the object store


class Job:
    """The tiles of every frame, sent to the kept tile workers one at a time each as they come
    free (or, with --keep-workers 0 or when no worker is left, as Ray tasks), and each frame
    merged when its last tile is in."""

    def __init__(self, args: argparse.Namespace, render_args: list[str], first_listing: Listing) -> None:
        import ray

        self.ray = ray
        self.args = args
        self.render_args = render_args
        self.first_listing = first_listing
        self.pending: dict[object, tuple[int, object]] = {}  # tile's ref -> (item, worker or None)
        self.probes: dict[object, object] = {}  # a starting worker's ready() -> its handle
        self.idle: list[object] = []
        self.attempts: collections.Counter[tuple[int, int]] = collections.Counter()
        self.version = pool_version(args.cpus_per_tile)

    # --- the tile workers ---

    def open_pool(self) -> list[object]:
        ray = self.ray
        from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

        version = self.version
        self.retire_others(ours_too=False)
        trace("other versions' tile workers listed")
        worker_class = ray.remote(TileWorker)
        workers = []
        nodes = ray.nodes()
        trace("nodes listed")
        for node in nodes:
            slots = int(node["Resources"].get("CPU", 0)) // self.args.cpus_per_tile if node["Alive"] else 0
            for slot in range(slots):
                # Hard affinity: a worker whose process dies restarts on its node; one whose
                # node dies is gone, and its tile goes to another.
                workers.append(
                    worker_class.options(
                        name=f"{POOL_PREFIX}{version}-{node['NodeID']}-{slot}",
                        namespace=POOL_NAMESPACE,
                        get_if_exists=True,
                        lifetime="detached",
                        num_cpus=self.args.cpus_per_tile,
                        max_restarts=-1,
                        scheduling_strategy=NodeAffinitySchedulingStrategy(node["NodeID"], soft=False),
                    ).remote(self.args.keep_workers)
                )
        return workers

    def retire_others(self, ours_too: bool) -> None:
        """Ends the tile workers of other versions at once, and with `ours_too` (--keep-workers
        0) this version's too, once their current tile is done: they hold CPUs that this
        job's workers, or its tasks, need. (A tile of another job that a killed worker was
        running fails over as when a worker dies.)"""
        ray = self.ray
        for actor in ray.util.list_named_actors(all_namespaces=True):
            if actor["namespace"] != POOL_NAMESPACE or not actor["name"].startswith(POOL_PREFIX):
                continue
            ours = actor["name"].startswith(f"{POOL_PREFIX}{self.version}-")
            if ours and not ours_too:
                continue
            try:
                handle = ray.get_actor(actor["name"], namespace=POOL_NAMESPACE)
                if ours:
                    handle.retire.remote()
                else:
                    # Not by asking: a worker of another version may not answer as this one.
                    ray.kill(handle, no_restart=True)
                trace(f"ended {actor['name']}")
            except (ValueError, ray.exceptions.RayError):
                pass

    def cancel(self) -> None:
        for ref, (_, worker) in self.pending.items():
            try:
                self.ray.cancel(ref, force=worker is None)
            except Exception:
                pass

    # --- the job ---

    def payload(self, value: object, digest: str, size: int) -> Payload:
        return (digest, value if size <= SMALL_OBJECT else [self.ray.put(value)])

    def run(self) -> int:
        ray, args = self.ray, self.args
        workers = self.open_pool() if args.keep_workers > 0 else []
        if not workers:
            self.retire_others(ours_too=True)
        self.probes = {w.ready.remote(): w for w in workers}
        trace(f"{len(workers)} tile workers asked for")
        # Two tiles a worker: the parts of a frame differ in cost (Cornell's left half is 0.4 s
        # slower than its right at 64 spp), and a worker done early takes the next one.
        tiles_default = TILES_PER_WORKER * max(1, int(ray.cluster_resources().get("CPU", 1)) // args.cpus_per_tile)
        binary_bytes = Path(args.shadecut).read_bytes() if args.ship_binary else None
        binary = None
        if binary_bytes is not None:
            binary = self.payload(binary_bytes, hashlib.sha256(binary_bytes).hexdigest()[:20], len(binary_bytes))
        binary_ref = None
        queue: collections.deque[tuple[int, object]] = collections.deque()
        frames: list[tuple[Path, list[Tile], dict[int, bytes]]] = []
        bundles: list[SceneBundle] = []
        sent: dict[int, Payload] = {}  # frame -> its bundle as tile workers are sent it
        refs: dict[int, object] = {}  # frame -> its bundle in the object store, for tasks
        for number, frame in enumerate(args.frame_list):
            frame_args = for_frame(self.render_args, frame)
            listing = self.first_listing if number == 0 else Listing(args.shadecut, args.scene, frame_args)
            bundle = listing.bundle()
            tiles = make_tiles(bundle.width, bundle.height, args.tiles or (None if args.tile_size else tiles_default), args.tile_size)
            bundles.append(bundle)
            for tile in tiles:
                queue.append((number, tile))
            frames.append((Path(for_frame([args.output], frame)[0]), tiles, {}))
        trace(f"{len(queue)} tiles queued")
        from tqdm import tqdm

        started = time.monotonic()
        progress = tqdm(total=len(queue), unit="tile", desc="tiles", file=sys.stderr)
        task = None
        alive = len(workers)
        with progress:
            while queue or self.pending:
                while queue and self.idle:
                    worker = self.idle.pop()
                    item = queue.popleft()
                    number, tile = item
                    frame_args = for_frame(self.render_args, args.frame_list[number])
                    if number not in sent:
                        bundle = bundles[number]
                        sent[number] = self.payload(bundle, bundle.digest(), sum(len(d) for d in bundle.files.values()))
                    call = worker.render.options(max_task_retries=args.retries)
                    self.pending[call.remote(sent[number], bundles[number].scene, binary, frame_args, tile.crop, args.cpus_per_tile, args.keep_workers)] = (item, worker)
                if queue and alive == 0:
                    # No tile worker (--keep-workers 0, or every one is gone): Ray tasks.
                    if task is None:
                        trace("tiles as Ray tasks")
                        remote = ray.remote(render_tile)
                        # SPREAD starts tiles on every node at once; the default fills the
                        # driver's node first (docs/PERFORMANCE.md).
                        task = remote.options(num_cpus=args.cpus_per_tile, max_retries=args.retries, scheduling_strategy="SPREAD")
                        if binary_bytes is not None and binary_ref is None:
                            binary_ref = ray.put(binary_bytes)
                    while queue:
                        item = queue.popleft()
                        number, tile = item
                        if number not in refs:
                            refs[number] = ray.put(bundles[number])
                        self.pending[task.remote(refs[number], binary_ref, for_frame(self.render_args, args.frame_list[number]), tile.crop, args.cpus_per_tile)] = (item, None)
                done, _ = ray.wait([*self.pending, *self.probes], num_returns=1)
                ref = done[0]
                if ref in self.probes:
                    worker = self.probes.pop(ref)
                    try:
                        trace(f"tile worker ready (pid {ray.get(ref)})")
                        self.idle.append(worker)
                    except ray.exceptions.RayError as error:
                        trace(f"tile worker lost: {describe(error)}")
                        alive -= 1
                    continue
                item, worker = self.pending.pop(ref)
                number, tile = item
                try:
                    crop = ray.get(ref)
                except ray.exceptions.RayActorError as error:
                    # The worker is gone for good (its node died, or it retired as the job
                    # came): the tile goes to another, or to a task.
                    alive -= 1
                    self.attempts[(number, tile.index)] += 1
                    trace(f"{tile}: tile worker lost: {describe(error)}")
                    if self.attempts[(number, tile.index)] <= args.retries:
                        queue.appendleft(item)
                        continue
                    return self.failed(progress, number, tile, error)
                except ray.exceptions.RayError as error:
                    return self.failed(progress, number, tile, error)
                if worker is not None:
                    self.idle.append(worker)
                output, tiles, crops = frames[number]
                crops[tile.index] = crop
                progress.update(1)
                trace(f"{tile} in")
                if len(crops) == len(tiles):
                    merge(args.shadecut, [crops[k] for k in range(len(tiles))], output)
                    crops.clear()
                    trace(f"merged {output}")
        print(f"wrote {', '.join(str(f[0]) for f in frames)} ({sum(len(f[1]) for f in frames)} tiles in {time.monotonic() - started:.2f} s)")
        return 0

    def failed(self, progress, number: int, tile: Tile, error: Exception) -> int:
        self.cancel()
        progress.close()
        frame = "" if self.args.frame_list == [None] else f"frame {self.args.frame_list[number]}, "
        print(f"error: {frame}{tile} failed: {describe(error)}", file=sys.stderr)
        return 1


def describe(error: Exception) -> str:
    """The tile's own message, without Ray's traceback around it. (A tile worker started by an
    earlier job raises that job's TileFailed, a class of the same name.)"""
    cause = getattr(error, "cause", None)
    if type(cause).__name__ == "TileFailed":
        return str(cause)
    return str(error).strip().splitlines()[-1] if str(error).strip() else type(error).__name__


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
