"""``specrepair scenes``: the built-in scenes, one line each (task, things, events), and
``specrepair scenes NAME --png FILE``: one scene (built-in or a scene file) rendered from the
viewer camera, the view of the recordings, as a PNG. ``--json``: the names with their lines."""

from __future__ import annotations

import argparse
from pathlib import Path

from common.scene_words import summary
from common.scenes import Scene, builtin_scene_names, load_scene
from services.cli.errors import CommandError
from services.cli.output import print_json, scene_argument


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "scenes", help="list the built-in scenes, or render one as a PNG",
        description="Without NAME: every built-in scene with a one-line description. With "
                    "NAME (a built-in scene's name or a scene file): its description, and "
                    "with --png FILE its picture from the viewer camera.")
    parser.add_argument("name", nargs="?", metavar="NAME",
                        help="a built-in scene's name or a scene file's path")
    parser.add_argument("--png", metavar="FILE", help="render NAME from the viewer camera")
    parser.add_argument("--json", action="store_true", help="one JSON document on stdout")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.png and not args.name:
        raise CommandError("--png needs a scene NAME")
    scenes = [scene_argument(args.name)] if args.name \
        else [load_scene(name) for name in builtin_scene_names()]
    if args.png:
        render_png(scenes[0], Path(args.png))
    if args.json:
        print_json({"scenes": [{"name": s.name, "task": s.task, "description": summary(s)}
                               for s in scenes]})
        return 0
    width = max(len(s.name) for s in scenes)
    for scene in scenes:
        print(f"{scene.name:<{width}}  {summary(scene)}")
    if args.png:
        print(f"wrote {args.png}")
    return 0


def render_png(scene: Scene, path: Path) -> None:
    """``scene`` built and settled, from the viewer camera, written to ``path``."""
    from services.robot.scene_picture import scene_png

    if path.suffix.lower() != ".png":
        raise CommandError(f"--png {path}: the file name must end in .png")
    try:
        picture = scene_png(scene)
    except RuntimeError as exc:  # no GL here
        raise CommandError(f"cannot render scene {scene.name!r}: {exc}", status=1) from None
    from common.files import InTheWay, OutputFileError, write_file
    try:   # never through a symlink or into a FIFO planted in the way (common.files)
        write_file(path, picture)
    except InTheWay as exc:
        raise CommandError(f"--png: {exc}") from None
    except (OutputFileError, OSError) as exc:
        raise CommandError(f"cannot write --png {path}: {exc}", status=1) from None
