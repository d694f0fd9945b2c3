"""A real two-node Ray cluster on 127.0.0.1 for the farm tests, the shadecut binary, and a
reader of EXR pixel bits.

Ray binds its servers to the node's address, and takes that from the default route whenever
there is one (a `--node-ip-address` or `--address` of 127.0.0.1 is rewritten to it). So the
cluster is started in a network namespace of this test process's own whose only interface is
loopback: there Ray's node address is 127.0.0.1 and nothing it serves is reachable from
another machine.

Every process the cluster starts is ended at the end of the session, also when a test fails:
each `ray start --block` runs in its own session and is stopped by its group, then any process
left whose command line names the cluster's private temp folder is killed (never all Ray
processes of the machine: `ray stop` would also end someone else's cluster).
"""

from __future__ import annotations

import ctypes
import fcntl
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import struct

import numpy as np
import OpenEXR
import pytest

REPO = Path(__file__).resolve().parents[2]
DRIVER = REPO / "farm" / "ray_render.py"

# A small Cornell box whose tiles each take long enough (about 0.5 s on one core) that a test
# can find one running and kill its worker.
SMALL_FRAME = ["--set", "render.width=64", "--set", "render.height=64", "--spp", "192"]


@pytest.fixture(scope="session")
def shadecut() -> Path:
    path = Path(os.environ.get("SHADECUT", REPO / "target" / "release" / "shadecut"))
    if not path.is_file():
        pytest.fail(f"no shadecut binary at {path}: run `cargo build --release` first, or set SHADECUT")
    return path


@pytest.fixture(scope="session")
def cluster_dir() -> Iterator[Path]:
    """The cluster's private temp folder. Short: Ray's socket paths in it must stay under the
    Unix limit of 107 bytes."""
    path = Path(tempfile.mkdtemp(prefix="rayfarm-", dir="/tmp"))
    yield path
    shutil.rmtree(path, ignore_errors=True)


@pytest.fixture(scope="session")
def node_env(shadecut: Path, cluster_dir: Path) -> dict[str, str]:
    """The environment of the Ray nodes and the driver: shadecut on the PATH, as on a farm
    node, and TMPDIR and HOME in the cluster's folder, so that the folder a killed worker's
    tile leaves goes with the cluster."""
    env = dict(os.environ)
    env["TMPDIR"] = str(cluster_dir)
    # A ~/.ray/auth_token left by a local cluster (ray.init) would turn on token
    # authentication in the head and not in the rest.
    env["HOME"] = str(cluster_dir)
    env["PATH"] = f"{shadecut.parent}{os.pathsep}{Path(sys.executable).parent}{os.pathsep}{env['PATH']}"
    env.pop("RAY_ADDRESS", None)
    env["RAY_USAGE_STATS_ENABLED"] = "0"
    return env


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def processes_naming(text: str) -> list[int]:
    """The ids of this machine's processes whose command line contains `text`."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and int(entry.name) != os.getpid():
            try:
                if text.encode() in (entry / "cmdline").read_bytes():
                    found.append(int(entry.name))
            except OSError:
                continue
    return found


def live_members(group: int) -> list[int]:
    """The processes of a process group that are not zombies (which only wait to be reaped)."""
    members = []
    for entry in Path("/proc").iterdir():
        try:
            state, _parent, process_group = (entry / "stat").read_text().rsplit(")", 1)[1].split()[:3]
        except (OSError, ValueError):
            continue
        if int(process_group) == group and state != "Z":
            members.append(int(entry.name))
    return members


def stop_cluster(nodes: list[subprocess.Popen[bytes]], cluster_dir: Path) -> None:
    """Asks each node's `ray start --block` to stop its processes, then kills what is left of
    its process group and anything else that names the cluster's folder, until none is left."""
    for node in reversed(nodes):
        if live_members(node.pid):
            os.killpg(node.pid, signal.SIGTERM)
    deadline = time.monotonic() + 3
    for node in nodes:
        try:
            node.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            pass
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        left = [pid for n in nodes for pid in live_members(n.pid)]
        strays = processes_naming(str(cluster_dir))
        if not left and not strays:
            return
        for pid in left + strays:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        time.sleep(0.1)
    raise RuntimeError(f"processes still running after the cluster was stopped: {left + strays}")


def isolate_network() -> None:
    """Moves this process, and so every process it starts from now on, into a new network
    namespace with only `lo`, and brings `lo` up."""
    clone_newnet, clone_newuser = 0x40000000, 0x10000000
    flags = clone_newnet if os.geteuid() == 0 else clone_newnet | clone_newuser
    if ctypes.CDLL(None, use_errno=True).unshare(flags) != 0:
        pytest.fail(f"cannot make a network namespace for the Ray cluster: {os.strerror(ctypes.get_errno())}")
    siocgifflags, siocsifflags, iff_up = 0x8913, 0x8914, 0x1
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        request = struct.pack("16sH14x", b"lo", 0)
        flags_now = struct.unpack("16sH14x", fcntl.ioctl(s, siocgifflags, request))[1]
        fcntl.ioctl(s, siocsifflags, struct.pack("16sH14x", b"lo", flags_now | iff_up))


def listening_addresses() -> list[str]:
    """The local addresses of the TCP sockets listening in this network namespace, as hex
    (`/proc/net/tcp`: 0100007F is 127.0.0.1, 00000000 any address)."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] == "0A":  # LISTEN
                found.append(fields[1].split(":")[0])
    return found


def is_loopback(hex_address: str) -> bool:
    if len(hex_address) == 8:
        return hex_address.endswith("7F")  # 127.x.x.x, little-endian
    return hex_address == "00000000000000000000000001000000" or (hex_address.startswith("0000000000000000FFFF0000") and hex_address.endswith("7F"))


def wait_for_nodes(address: str, count: int, env: dict[str, str], timeout: float = 120) -> None:
    check = (
        "import ray, sys, time\n"
        f"ray.init(address='{address}', logging_level='ERROR', log_to_driver=False)\n"
        f"deadline = time.monotonic() + {timeout}\n"
        f"while sum(n['Alive'] for n in ray.nodes()) < {count} or ray.cluster_resources().get('CPU', 0) < {count}:\n"
        "    if time.monotonic() > deadline: sys.exit('the nodes did not join')\n"
        "    time.sleep(0.5)\n"
    )
    subprocess.run([sys.executable, "-c", check], env=env, check=True, timeout=timeout + 60)


@pytest.fixture(scope="session")
def ray_cluster(node_env: dict[str, str], cluster_dir: Path) -> Iterator[str]:
    """A head node and a second node joined to it by `ray start --address`, one CPU each."""
    isolate_network()
    port = free_port()
    address = f"127.0.0.1:{port}"
    common = ["--node-ip-address=127.0.0.1", "--num-cpus=1", "--object-store-memory=100000000", "--disable-usage-stats", "--block"]
    ray = str(Path(sys.executable).parent / "ray")
    nodes: list[subprocess.Popen[bytes]] = []
    try:
        logs = cluster_dir / "start.log"
        with logs.open("ab") as log:
            head = ["--head", f"--port={port}", f"--temp-dir={cluster_dir}", "--include-dashboard=false", "--dashboard-agent-listen-port", str(free_port())]
            nodes.append(subprocess.Popen([ray, "start", *head, *common], env=node_env, stdout=log, stderr=log, start_new_session=True))
            wait_for_nodes(address, 1, node_env)
            nodes.append(subprocess.Popen([ray, "start", f"--address={address}", *common], env=node_env, stdout=log, stderr=log, start_new_session=True))
            wait_for_nodes(address, 2, node_env)
        yield address
    finally:
        stop_cluster(nodes, cluster_dir)


Pixels = tuple[tuple[int, ...], tuple[int, ...], dict[str, tuple[str, tuple[int, ...], bytes]]]


def exr_pixels(path: Path) -> Pixels:
    """The display and data windows, and every channel's type, shape and raw bits."""
    with OpenEXR.File(str(path)) as image:
        # Read inside the `with`: the header is not there once the file is closed.
        header = image.header()
        display, data = (tuple(int(v) for v in np.asarray(header[key]).ravel()) for key in ("displayWindow", "dataWindow"))
        channels = {name: (str(c.pixels.dtype), c.pixels.shape, np.ascontiguousarray(c.pixels).tobytes()) for name, c in image.channels().items()}
    return display, data, channels


@pytest.fixture(scope="session")
def small_reference(shadecut: Path, tmp_path_factory: pytest.TempPathFactory) -> Pixels:
    """One whole-frame `shadecut render` of the small Cornell box: the pixels every farm
    render of it must have, bit for bit."""
    out = tmp_path_factory.mktemp("reference") / "cornell.exr"
    subprocess.run([str(shadecut), "render", str(REPO / "scenes" / "cornell.toml"), *SMALL_FRAME, "--threads", "2", "--quiet", "-o", str(out)], check=True)
    return exr_pixels(out)
