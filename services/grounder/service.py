"""The grounder service on the bus — a placeholder until issue 4 lands.

Its queryables decode every request (bad input gets ``bad_request``) and answer a valid one
with a typed ``not_implemented`` error; its subscriptions count and drop bad samples."""

from __future__ import annotations

import logging

from common import keys
from common.runner import Service, ServiceError

log = logging.getLogger(__name__)

service = Service("grounder", description="specrepair grounder (placeholder)")

NOT_YET = "the grounder service is not implemented yet (issue 4)"


@service.queryable(keys.GROUND)
def on_ground(request: object) -> object:
    raise ServiceError("not_implemented", NOT_YET)


def main(argv: list[str] | None = None) -> int:
    return service.run(argv)
