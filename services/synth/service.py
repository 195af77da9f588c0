"""The synth service on the bus — a placeholder until issue 3 lands.

Its queryables decode every request (bad input gets ``bad_request``) and answer a valid one
with a typed ``not_implemented`` error; its subscriptions count and drop bad samples."""

from __future__ import annotations

import logging

from common import keys
from common.runner import Service, ServiceError

log = logging.getLogger(__name__)

service = Service("synth", description="specrepair synth (placeholder)")

NOT_YET = "the synth service is not implemented yet (issue 3)"


@service.queryable(keys.SYNTHESIZE)
def on_synthesize(request: object) -> object:
    raise ServiceError("not_implemented", NOT_YET)


def main(argv: list[str] | None = None) -> int:
    return service.run(argv)
