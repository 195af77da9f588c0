"""Shared helpers of the commands: JSON output, bus arguments, scene arguments."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import msgspec

from common import config as bus_config
from common.scenes import Scene, SceneError, load_scene
from services.cli.errors import CommandError

_json = msgspec.json.Encoder()


def print_json(document: Any) -> None:
    """One JSON document on stdout, and nothing else there."""
    sys.stdout.write(_json.encode(document).decode() + "\n")
    sys.stdout.flush()


def add_bus_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--connect", action="append", metavar="ENDPOINT",
                        help=f"router endpoint (default {bus_config.DEFAULT_ENDPOINT}, "
                             f"${bus_config.CONNECT_ENV} or ${bus_config.CONFIG_ENV})")


def scene_argument(value: str) -> Scene:
    """``--scene S``: a built-in scene's name or a scene file's path."""
    try:
        return load_scene(value)
    except SceneError as exc:
        raise CommandError(str(exc)) from None
