"""The dialog service on the bus — a placeholder until issue 7 lands.

Its queryables decode every request (bad input gets ``bad_request``) and answer a valid one
with a typed ``not_implemented`` error; its subscriptions count and drop bad samples."""

from __future__ import annotations

import logging

from common import keys
from common.runner import Service, ServiceError

log = logging.getLogger(__name__)

service = Service("dialog", description="specrepair dialog (placeholder)")

NOT_YET = "the dialog service is not implemented yet (issue 7)"


@service.subscriber(keys.UTTERANCE)
def on_utterance(message: object) -> None:
    log.debug("ignoring a valid %s: %s", type(message).__name__, NOT_YET)


def main(argv: list[str] | None = None) -> int:
    return service.run(argv)
