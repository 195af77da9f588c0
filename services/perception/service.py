"""The perception service on the bus — a placeholder until issue 6 lands.

Its queryables decode every request (bad input gets ``bad_request``) and answer a valid one
with a typed ``not_implemented`` error; its subscriptions count and drop bad samples."""

from __future__ import annotations

import logging

from common import keys
from common.runner import Service, ServiceError

log = logging.getLogger(__name__)

service = Service("perception", description="specrepair perception (placeholder)")

NOT_YET = "the perception service is not implemented yet (issue 6)"


@service.queryable(keys.WORLD)
def on_world(request: object) -> object:
    raise ServiceError("not_implemented", NOT_YET)


@service.subscriber(keys.RGBD)
def on_rgbd(message: object) -> None:
    log.debug("ignoring a valid %s: %s", type(message).__name__, NOT_YET)


def main(argv: list[str] | None = None) -> int:
    return service.run(argv)
