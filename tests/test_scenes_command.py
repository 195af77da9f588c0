"""``specrepair scenes``: the 16 built-ins a line each, and one rendered from the viewer camera."""

from __future__ import annotations

import json
import os

import cv2
import numpy as np

from common.scenes import builtin_scene_names
from services.cli import main


def test_scenes_lists_every_built_in_with_a_line_that_says_what_is_on_the_table(capsys):
    assert main(["scenes"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == builtin_scene_names() and len(lines) == 16
    assert "sorting-03   sorting: a red cube on the left, two blue cubes, and two open bins" in lines
    assert any(line.startswith("sorting-05 ") and line.endswith("the right lid opens at 6 s")
               for line in lines)
    assert main(["scenes", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)["scenes"]
    assert [s["name"] for s in listed] == builtin_scene_names()
    assert {s["task"] for s in listed} == {"sorting", "stacking"}


def test_scenes_renders_one_from_the_viewer_camera(tmp_path, capsys):
    path = tmp_path / "stacking-03.png"
    assert main(["scenes", "stacking-03", "--png", str(path)]) == 0
    image = cv2.imread(str(path))
    assert image is not None and image.shape == (540, 960, 3)
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    blue = cv2.inRange(hsv, np.array([100, 150, 80]), np.array([130, 255, 255]))
    green = cv2.inRange(hsv, np.array([40, 120, 60]), np.array([80, 255, 255]))
    assert blue.sum() > 0 and green.sum() > 0  # the cubes are in the picture
    assert f"wrote {path}" in capsys.readouterr().out


def test_scenes_refuses_a_png_without_a_scene_and_an_unknown_scene_in_one_line(capsys):
    assert main(["scenes", "--png", "x.png"]) == 2
    assert main(["scenes", "no-such-scene"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("specrepair scenes: ") for line in err)


def test_scenes_png_is_never_written_through_a_symlink_or_into_a_fifo(tmp_path, capsys):
    # found as a stranger: `scenes --png` wrote with a plain open, through a symlink planted
    # in the way (overwriting its target) and into a FIFO (blocking until someone read it)
    victim = tmp_path / "victim.txt"
    victim.write_text("the victim's own words\n")
    (tmp_path / "link.png").symlink_to(victim)
    os.mkfifo(tmp_path / "fifo.png")
    for name in ("link.png", "fifo.png"):
        assert main(["scenes", "sorting-01", "--png", str(tmp_path / name)]) == 2
        err = capsys.readouterr().err
        assert err.strip().count("\n") == 0 and "is in the way" in err, err
    assert victim.read_text() == "the victim's own words\n"
