"""The grounder service on the bus: ``specrepair/grounder/v1/ground``.

Interface: queryable ``keys.GROUND`` — ``GroundRequest`` (instruction text and world) in,
``GroundReply`` (scopes, formulas, spec, Grounding Set, referring expressions, problems) out. An
instruction it cannot understand is not an error: the reply says what it could not understand in
``problems``. Settings: none beyond the runner's (bus endpoint, log level); the model is the one
packaged with the service (``data/model.json.gz``), loaded once at start.
"""

from __future__ import annotations

import logging

from common import keys
from common.messages import GroundReply, GroundRequest
from common.runner import Service, ServiceError, service_main
from services.grounder.core import ground
from services.grounder.model import default_model

log = logging.getLogger(__name__)

def build() -> Service:
    """The grounder's Service with its one queryable (a fresh one each call, e.g. for tests)."""
    grounder = Service("grounder", description="specrepair grounder: instruction -> GR(1) spec")

    @grounder.queryable(keys.GROUND)
    def on_ground(request: GroundRequest) -> GroundReply:
        if not request.text.strip():
            raise ServiceError("bad_request", "empty instruction text: say what to pick up, "
                                              "drop or stack")
        return ground(request.text, request.world, default_model(), request.choices)

    return grounder


main = service_main(build, before=default_model)  # load before the first query, not during it
