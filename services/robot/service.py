"""The robot service on the bus — a placeholder until issue 5 lands.

Its queryables decode every request (bad input gets ``bad_request``) and answer a valid one
with a typed ``not_implemented`` error; its subscriptions count and drop bad samples."""

from __future__ import annotations

import logging

from common import keys
from common.runner import Service, ServiceError

log = logging.getLogger(__name__)

service = Service("robot", description="specrepair robot (placeholder)")

NOT_YET = "the robot service is not implemented yet (issue 5)"


@service.queryable(keys.EXECUTE)
def on_execute(request: object) -> object:
    raise ServiceError("not_implemented", NOT_YET)


@service.queryable(keys.SCENE)
def on_scene(request: object) -> object:
    raise ServiceError("not_implemented", NOT_YET)


@service.subscriber(keys.WORLD)
def on_world(message: object) -> None:
    log.debug("ignoring a valid %s: %s", type(message).__name__, NOT_YET)


def main(argv: list[str] | None = None) -> int:
    return service.run(argv)
