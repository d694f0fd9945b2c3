"""The farm bridges on real engines: farm/ray_render.py on a two-node local Ray cluster, and
farm/openjd/render-tiles.yaml under `openjd run`. Each merged frame must have the bits of one
whole-frame `shadecut render`."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from conftest import DRIVER, REPO, SMALL_FRAME, Pixels, exr_pixels, is_loopback, listening_addresses, processes_naming

CORNELL = REPO / "scenes" / "cornell.toml"
TEMPLATE = REPO / "farm" / "openjd" / "render-tiles.yaml"


def run_driver(address: str, env: dict[str, str], *args: str, timeout: float = 240) -> subprocess.CompletedProcess[str]:
    command = [sys.executable, str(DRIVER), str(CORNELL), "--address", address, *args]
    return subprocess.run(command, env=env, capture_output=True, text=True, timeout=timeout)


def test_pixel_comparison_tells_renders_apart(shadecut: Path, small_reference: Pixels, tmp_path: Path) -> None:
    # The comparison the other tests rely on sees one sample per pixel less.
    out = tmp_path / "fewer.exr"
    frame = [a if a != "192" else "191" for a in SMALL_FRAME]
    subprocess.run([str(shadecut), "render", str(CORNELL), *frame, "--quiet", "-o", str(out)], check=True)
    fewer = exr_pixels(out)
    assert fewer[:2] == small_reference[:2]
    assert fewer != small_reference


def test_six_tiles_on_two_nodes_have_the_pixels_of_one_render(ray_cluster: str, node_env: dict[str, str], small_reference: Pixels, tmp_path: Path) -> None:
    out = tmp_path / "farm.exr"
    run = run_driver(ray_cluster, node_env, "-o", str(out), "--tiles", "6", *SMALL_FRAME)
    assert run.returncode == 0, run.stderr
    assert "6/6" in run.stderr, run.stderr  # tqdm's tiles done of total
    assert exr_pixels(out) == small_reference


@pytest.mark.parametrize("mode", [[], ["--keep-workers", "0"]], ids=["kept tile workers", "ray tasks"])
def test_a_killed_worker_is_retried_and_the_pixels_stay_the_same(ray_cluster: str, node_env: dict[str, str], small_reference: Pixels, tmp_path: Path, mode: list[str]) -> None:
    # A kept tile worker (a Ray actor) restarts and reruns its tile; a task's worker is
    # replaced and the task rerun.
    out = tmp_path / "farm.exr"
    killed: list[tuple[int, int]] = []

    def kill_one_worker() -> None:
        # The Ray worker that runs a tile is the parent of its `shadecut render --crop`.
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not killed:
            for render in processes_naming("shadecut-tile-"):
                try:
                    status = Path(f"/proc/{render}/status").read_text()
                except OSError:
                    continue
                worker = int(next(line.split()[1] for line in status.splitlines() if line.startswith("PPid:")))
                os.kill(worker, signal.SIGKILL)
                killed.append((worker, render))
                return
            time.sleep(0.01)

    killer = threading.Thread(target=kill_one_worker)
    killer.start()
    run = run_driver(ray_cluster, node_env, "-o", str(out), "--tiles", "6", *mode, *SMALL_FRAME)
    killer.join()
    assert killed, "no tile was found running"
    assert run.returncode == 0, run.stderr
    assert exr_pixels(out) == small_reference
    # The killed worker's render died with it instead of running on as an orphan.
    assert has_ended(killed[0][1])


def has_ended(pid: int) -> bool:
    try:
        return "(zombie)" in Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return True


def test_a_tile_that_fails_stops_the_job_naming_it_and_writes_nothing(ray_cluster: str, node_env: dict[str, str], shadecut: Path, tmp_path: Path) -> None:
    # A shadecut that fails the second tile's crop (columns 21..42 of the top row) every time;
    # shipped to the nodes with --ship-binary.
    failing = tmp_path / "failing-shadecut"
    failing.write_text(f'#!/bin/sh\ncase " $* " in *" --crop 21,0,42,32 "*) echo "error: no memory for tile" >&2; exit 1;; esac\nexec "{shadecut}" "$@"\n')
    failing.chmod(0o755)
    out = tmp_path / "farm.exr"
    run = run_driver(ray_cluster, node_env, "-o", str(out), "--tiles", "6", "--shadecut", str(failing), "--ship-binary", *SMALL_FRAME)
    assert run.returncode != 0
    assert "error: tile 1 (crop 21,0,42,32) failed: shadecut render exited with 1: error: no memory for tile" in run.stderr, run.stderr
    assert not out.exists() and not out.with_suffix(".png").exists()
    assert list(tmp_path.iterdir()) == [failing]


def test_frames_render_one_output_each_by_a_set_key(ray_cluster: str, node_env: dict[str, str], shadecut: Path, tmp_path: Path) -> None:
    frame = ["--set", "render.width=24", "--set", "render.height=16", "--spp", "4"]
    run = run_driver(ray_cluster, node_env, "-o", str(tmp_path / "seed.{frame:02d}.exr"), "--tiles", "2", "--frames", "3-5x2", "--set", "render.seed={frame}", *frame)
    assert run.returncode == 0, run.stderr
    assert sorted(p.name for p in tmp_path.glob("*.exr")) == ["seed.03.exr", "seed.05.exr"]
    for number in (3, 5):
        one = tmp_path / f"one.{number}.exr"
        subprocess.run([str(shadecut), "render", str(CORNELL), *frame, "--seed", str(number), "--quiet", "-o", str(one)], check=True)
        assert exr_pixels(tmp_path / f"seed.{number:02d}.exr") == exr_pixels(one)


def tile_workers(address: str, env: dict[str, str]) -> list[str]:
    """The names of the kept tile workers alive on the cluster."""
    script = (
        "import json, ray\n"
        f"ray.init(address='{address}', logging_level='ERROR', log_to_driver=False)\n"
        "print(json.dumps(sorted(a['name'] for a in ray.util.list_named_actors(all_namespaces=True) if a['namespace'] == 'shadecut')))\n"
    )
    return json.loads(subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True).stdout.splitlines()[-1])


def worker_pids(stderr: str) -> set[str]:
    return set(re.findall(r"tile worker ready \(pid (\d+)\)", stderr))


def test_a_second_job_reuses_the_kept_tile_workers(ray_cluster: str, node_env: dict[str, str], small_reference: Pixels, tmp_path: Path) -> None:
    env = {**node_env, "SHADECUT_FARM_TRACE": "1"}
    runs = [run_driver(ray_cluster, env, "-o", str(tmp_path / f"farm{k}.exr"), "--tiles", "4", *SMALL_FRAME) for k in range(2)]
    for k, run in enumerate(runs):
        assert run.returncode == 0, run.stderr
        assert exr_pixels(tmp_path / f"farm{k}.exr") == small_reference
    assert len(worker_pids(runs[0].stderr)) == 2, runs[0].stderr  # one a node
    assert worker_pids(runs[1].stderr) == worker_pids(runs[0].stderr), runs[1].stderr
    names = tile_workers(ray_cluster, node_env)
    assert len(names) == 2 and all(n.startswith("tile-worker-") for n in names), names


def test_tile_workers_of_another_version_are_ended_and_not_used(ray_cluster: str, node_env: dict[str, str], small_reference: Pixels, tmp_path: Path) -> None:
    # A worker left by another version of the driver, holding a CPU as a kept worker does: the
    # job asks it to end (its CPU is needed) and renders on workers of its own version.
    stale = (
        "import ray, time\n"
        f"ray.init(address='{ray_cluster}', logging_level='ERROR', log_to_driver=False)\n"
        "@ray.remote(num_cpus=1)\n"
        "class Old:\n"
        "    def ready(self): return 1\n"
        "    def render(self, *args): raise RuntimeError('a stale worker was used')\n"
        "    def retire(self): ray.actor.exit_actor()\n"
        "old = Old.options(name='tile-worker-0000000000000000-stale-0', namespace='shadecut', lifetime='detached').remote()\n"
        "ray.get(old.ready.remote())\n"
    )
    run_driver(ray_cluster, node_env, "-o", str(tmp_path / "release.exr"), "--keep-workers", "0", "--tiles", "1", "--set", "render.width=4", "--set", "render.height=4", "--spp", "1")
    subprocess.run([sys.executable, "-c", stale], env=node_env, check=True, timeout=120)
    assert "tile-worker-0000000000000000-stale-0" in tile_workers(ray_cluster, node_env)
    out = tmp_path / "farm.exr"
    run = run_driver(ray_cluster, node_env, "-o", str(out), "--tiles", "6", *SMALL_FRAME)
    assert run.returncode == 0, run.stderr
    assert exr_pixels(out) == small_reference
    deadline = time.monotonic() + 30
    while "tile-worker-0000000000000000-stale-0" in tile_workers(ray_cluster, node_env):
        assert time.monotonic() < deadline, "the stale worker did not end"
        time.sleep(0.5)


def test_idle_tile_workers_end_and_keep_workers_0_runs_ray_tasks(ray_cluster: str, node_env: dict[str, str], small_reference: Pixels, tmp_path: Path) -> None:
    env = {**node_env, "SHADECUT_FARM_TRACE": "1"}
    run = run_driver(ray_cluster, env, "-o", str(tmp_path / "kept.exr"), "--tiles", "2", "--keep-workers", "2", *SMALL_FRAME)
    assert run.returncode == 0, run.stderr
    deadline = time.monotonic() + 60
    while tile_workers(ray_cluster, node_env):
        assert time.monotonic() < deadline, "idle tile workers did not end"
        time.sleep(0.5)
    out = tmp_path / "tasks.exr"
    run = run_driver(ray_cluster, env, "-o", str(out), "--tiles", "6", "--keep-workers", "0", *SMALL_FRAME)
    assert run.returncode == 0, run.stderr
    assert "tiles as Ray tasks" in run.stderr and not worker_pids(run.stderr), run.stderr
    assert exr_pixels(out) == small_reference
    assert tile_workers(ray_cluster, node_env) == []


def openjd(node_env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(Path(sys.executable).parent / "openjd"), "run", str(TEMPLATE), *args], env=node_env, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def openjd_job(shadecut: Path, node_env: dict[str, str], tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[str]]:
    """The template run whole by `openjd run` on the small frame, in 3 x 2 tiles."""
    work = tmp_path_factory.mktemp("openjd")
    params = [f"Scene={CORNELL}", f"SceneDir={REPO}", f"Output={work / 'cornell.exr'}", f"TileDir={work / 'tiles'}", "Columns=3", "Rows=2", f"RenderArgs={' '.join(SMALL_FRAME)} --threads 1 --quiet", f"Shadecut={shadecut}"]
    run = openjd(node_env, *(a for p in params for a in ("-p", p)))
    assert run.returncode == 0, run.stdout + run.stderr
    return work, params


def test_openjd_run_of_the_template_has_the_pixels_of_one_render(openjd_job: tuple[Path, list[str]], small_reference: Pixels) -> None:
    work, _ = openjd_job
    assert len(list((work / "tiles").glob("tile-*.exr"))) == 6
    assert exr_pixels(work / "cornell.exr") == small_reference


def test_the_assemble_step_fails_on_a_missing_tile(openjd_job: tuple[Path, list[str]], node_env: dict[str, str]) -> None:
    work, params = openjd_job
    (work / "tiles" / "tile-c2-r1.exr").unlink()
    params = [p if not p.startswith("Output=") else f"Output={work / 'again.exr'}" for p in params]
    run = openjd(node_env, "--step", "Assemble", "--no-run-dependencies", *(a for p in params for a in ("-p", p)))
    assert run.returncode != 0
    assert "error: missing tile: column 2 row 1" in run.stdout + run.stderr
    assert not (work / "again.exr").exists()


def test_the_cluster_listens_on_loopback_only(ray_cluster: str) -> None:
    listening = listening_addresses()
    assert len(listening) >= 3, listening  # the GCS and both raylets at least
    assert [a for a in listening if not is_loopback(a)] == []


@pytest.fixture
def warm_driver(ray_cluster: str, node_env: dict[str, str], tmp_path: Path) -> Iterator[Path]:
    """A warm driver (`--serve`) on the cluster, stopped by SIGTERM at the end, also when the
    test fails."""
    sock = tmp_path / "farm.sock"
    server = subprocess.Popen([sys.executable, str(DRIVER), "--serve", str(sock), "--address", ray_cluster], env=node_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = server.stdout.readline()
        assert "listening on" in line, line + server.stderr.read()
        yield sock
    finally:
        server.send_signal(signal.SIGTERM)
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()
            raise
    assert not sock.exists(), "the warm driver left its socket"


def test_a_warm_driver_runs_each_job_with_the_pixels_of_one_render(warm_driver: Path, node_env: dict[str, str], shadecut: Path, small_reference: Pixels, tmp_path: Path) -> None:
    # The client side must import neither Ray nor tqdm (what the warm driver saves a job):
    # packages of those names that fail on import come first on the client's path.
    poisoned = tmp_path / "poisoned"
    for name in ("ray", "tqdm"):
        (poisoned / name).mkdir(parents=True)
        (poisoned / name / "__init__.py").write_text(f"raise ImportError('the client imported {name}')\n")
    client_env = {**node_env, "PYTHONPATH": str(poisoned)}

    def client(*args: str, env: dict[str, str] = client_env) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, str(DRIVER), str(CORNELL), *args], env=env, capture_output=True, text=True, timeout=240)

    for k in range(2):
        out = tmp_path / f"warm{k}.exr"
        run = client("-o", str(out), "--tiles", "6", "--server", str(warm_driver), *SMALL_FRAME)
        assert run.returncode == 0, run.stderr
        assert "6/6" in run.stderr and f"wrote {out}" in run.stdout, run.stdout + run.stderr
        assert exr_pixels(out) == small_reference
    # A tile that fails for good: the job stops naming it and writes nothing, and the warm
    # driver serves the next job (named by the environment this time, relative paths from the
    # client's folder).
    failing = tmp_path / "failing-shadecut"
    failing.write_text(f'#!/bin/sh\ncase " $* " in *" --crop 21,0,42,32 "*) echo "error: no memory for tile" >&2; exit 1;; esac\nexec "{shadecut}" "$@"\n')
    failing.chmod(0o755)
    out = tmp_path / "failed.exr"
    run = client("-o", str(out), "--tiles", "6", "--shadecut", str(failing), "--ship-binary", "--server", str(warm_driver), *SMALL_FRAME)
    assert run.returncode != 0
    assert "error: tile 1 (crop 21,0,42,32) failed: shadecut render exited with 1: error: no memory for tile" in run.stderr, run.stderr
    assert not out.exists()
    missing = subprocess.run([sys.executable, str(DRIVER), "no-such-scene.toml", "-o", "x.exr"], env={**client_env, "SHADECUT_FARM_SERVER": str(warm_driver)}, cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert missing.returncode != 0 and "no-such-scene.toml" in missing.stderr, missing.stderr
    run = subprocess.run([sys.executable, str(DRIVER), str(CORNELL), "-o", "relative.exr", "--tiles", "2", *SMALL_FRAME], env={**client_env, "SHADECUT_FARM_SERVER": str(warm_driver)}, cwd=tmp_path, capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, run.stderr
    assert exr_pixels(tmp_path / "relative.exr") == small_reference


def test_a_client_without_a_warm_driver_says_so(node_env: dict[str, str], tmp_path: Path) -> None:
    sock = tmp_path / "none.sock"
    run = subprocess.run([sys.executable, str(DRIVER), str(CORNELL), "-o", str(tmp_path / "x.exr"), "--server", str(sock)], env=node_env, capture_output=True, text=True, timeout=60)
    assert run.returncode == 2
    assert f"no warm farm driver at {sock}" in run.stderr, run.stderr
