"""The driver's own arithmetic, without a cluster: tiles cover the frame once, frame lists."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from ray_render import for_frame, make_tiles, parse_frames  # noqa: E402


@pytest.mark.parametrize(("width", "height", "tiles", "tile_size", "count"), [(64, 64, 6, None, 6), (7, 5, 5, None, 5), (64, 48, None, (20, 20), 12), (3, 3, 9, None, 9)])
def test_tiles_cover_every_pixel_once(width: int, height: int, tiles: int | None, tile_size: tuple[int, int] | None, count: int) -> None:
    made = make_tiles(width, height, tiles, tile_size)
    assert len(made) == count and [t.index for t in made] == list(range(count))
    covered = sorted((x, y) for t in made for y in range(t.y0, t.y1) for x in range(t.x0, t.x1))
    assert covered == sorted((x, y) for y in range(height) for x in range(width))


def test_too_many_tiles_for_the_image_is_an_error() -> None:
    with pytest.raises(SystemExit, match="do not fit a 4x4 image"):
        make_tiles(4, 4, 5, None)


def test_frame_lists() -> None:
    assert parse_frames("1-4") == [1, 2, 3, 4]
    assert parse_frames("1-9x4,20") == [1, 5, 9, 20]
    for bad in ("4-1", "x", "1-4x0", ""):
        with pytest.raises(SystemExit):
            parse_frames(bad)


def test_the_frame_number_goes_into_arguments_and_other_braces_stay() -> None:
    args = ["--set", "camera.fov={frame}", "--set", "materials.m.params={ Kd = 0.5 }", "out.{frame:04d}.exr"]
    assert for_frame(args, 7) == ["--set", "camera.fov=7", "--set", "materials.m.params={ Kd = 0.5 }", "out.0007.exr"]
