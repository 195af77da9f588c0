"""The synth service on the bus: ``specrepair/synth/v1/synthesize``.

Reads ``SynthRequest`` (a spec, an optional perceived env initial state, what to extract, the
assumptions the user already refused, a time limit) and answers ``SynthReply``: the verdict, the
controller or the counter-strategy, the ranked candidate assumptions and the core. Typed errors
come back as ``reply_err``: ``bad_request`` (a spec that cannot be read or encoded), ``too_large``
(too many variables, or a strategy past its bound) and ``timeout`` (a solve past its limit, which
the solver stops itself). All the work is ``services.synth.core.synthesize``.
"""

from __future__ import annotations

import logging

from common import keys
from common.messages import SynthReply, SynthRequest
from common.runner import Service, ServiceError
from common.spec import SpecError
from services.synth.core import synthesize
from services.synth.errors import SolveTimeout, SpecTooLarge, StrategyTooLarge, SynthError

log = logging.getLogger(__name__)

service = Service("synth", description="specrepair synth: GR(1) synthesis and assumption mining")


@service.queryable(keys.SYNTHESIZE)
def on_synthesize(request: SynthRequest) -> SynthReply:
    return answer(request)


def answer(request: SynthRequest) -> SynthReply:
    """The reply to one request, or a ``ServiceError`` with the error's code and reason."""
    try:
        outcome = synthesize(
            request.spec, init_state=request.init_state, want_strategy=request.want_strategy,
            want_counterstrategy=request.want_counterstrategy, mine=request.mine,
            rejected=request.rejected, time_limit_s=request.time_limit_s)
    except SpecError as error:
        raise ServiceError("bad_request", str(error)) from None
    except (SpecTooLarge, StrategyTooLarge) as error:
        raise ServiceError("too_large", str(error)) from None
    except SolveTimeout as error:
        raise ServiceError("timeout", str(error)) from None
    except SynthError as error:
        raise ServiceError("internal", str(error)) from None
    log.info("%s: %s in %.3f s", request.spec.name or "spec", outcome.verdict, outcome.seconds)
    return SynthReply(verdict=outcome.verdict, seconds=outcome.seconds,
                      controller=outcome.controller, counterstrategy=outcome.counterstrategy,
                      candidates=outcome.candidates, core=outcome.core)


def main(argv: list[str] | None = None) -> int:
    return service.run(argv)
