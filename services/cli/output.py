"""Shared helpers of the commands: JSON output, bus arguments, scene arguments."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

import msgspec

from services.cli.errors import CommandError

if TYPE_CHECKING:
    from common.scenes import Scene

# Zenoh's settings and the scenes are imported where they are used, so that a command that
# needs neither (synth) does not pay for them at start.

_json = msgspec.json.Encoder()


def print_json(document: Any) -> None:
    """One JSON document on stdout, and nothing else there."""
    sys.stdout.write(_json.encode(document).decode() + "\n")
    sys.stdout.flush()


def add_bus_arguments(parser: argparse.ArgumentParser) -> None:
    from common import config as bus_config
    parser.add_argument("--connect", action="append", metavar="ENDPOINT",
                        help=f"router endpoint (default {bus_config.DEFAULT_ENDPOINT}, "
                             f"${bus_config.CONNECT_ENV} or ${bus_config.CONFIG_ENV})")


def scene_argument(value: str) -> Scene:
    """``--scene S``: a built-in scene's name or a scene file's path."""
    from common.scenes import SceneError, load_scene
    try:
        return load_scene(value)
    except SceneError as exc:
        raise CommandError(str(exc)) from None
