"""The synth service on the bus: ``specrepair/synth/v1/synthesize``.

Reads ``SynthRequest`` (a spec, an optional perceived env initial state, what to extract, the
assumptions the user already refused, a time limit) and answers ``SynthReply``: the verdict, the
controller or the counter-strategy, the ranked candidate assumptions and the core (which the
dialog's explanations need, so the service always computes it). Typed errors come back as
``reply_err``: ``bad_request`` (a spec that cannot be read or encoded), ``too_large`` (too many
variables, or a strategy past its bound), ``timeout`` (past ``time_limit_s``, which covers
parsing, building the BDDs and solving) and ``internal`` (the solver's process died).

Each request is solved in a process of its own (``worker.run_in_child``), taken from a fork
server started with the service, and killed at its deadline; ``WORKERS`` requests are solved at
once, so one slow request never holds up the others. All the work is
``services.synth.core.synthesize``.
"""

from __future__ import annotations

import logging
import os

from common import keys
from common.messages import SynthReply, SynthRequest
from common.runner import Service, ServiceError, service_main
from common.spec import SpecError
from common.synthesis import SynthOutcome
from services.synth.errors import SolveTimeout, SpecTooLarge, StrategyTooLarge, SynthError
from services.synth.worker import WorkerDied, fork_server, run_in_child, solve_request

log = logging.getLogger(__name__)

WORKERS = int(os.environ.get("SPECREPAIR_SYNTH_WORKERS", "4"))
# Address space of one solver process; past it the request fails as "internal", alone.
MEMORY_BYTES = int(os.environ.get("SPECREPAIR_SYNTH_MEMORY_MB", "8192")) * 2**20

_processes = None  # the fork server's context, once started


def _start_fork_server(session=None) -> None:
    global _processes
    if _processes is None:
        _processes = fork_server()


def build(workers: int = WORKERS) -> Service:
    """The synth Service with its one queryable (a fresh one each call, e.g. for tests)."""
    synth = Service("synth", description="specrepair synth: GR(1) synthesis and assumption"
                                          " mining")
    synth.on_start(_start_fork_server)  # main starts it earlier, before Zenoh's threads

    @synth.queryable(keys.SYNTHESIZE, workers=workers)
    def on_synthesize(request: SynthRequest) -> SynthReply:
        return answer(request, isolated=True)

    return synth


def answer(request: SynthRequest, *, isolated: bool = False) -> SynthReply:
    """The reply to one request, or a ``ServiceError`` with the error's code and reason.

    ``isolated``: solved in a child process killed at the request's deadline (the service's
    way); otherwise in this process (tests, tools).
    """
    try:
        if isolated:
            outcome: SynthOutcome = run_in_child(
                solve_request, request, limit_s=request.time_limit_s,
                context=_processes, memory_bytes=MEMORY_BYTES)
        else:
            outcome = solve_request(request)
    except SpecError as error:
        raise ServiceError("bad_request", str(error)) from None
    except (SpecTooLarge, StrategyTooLarge) as error:
        raise ServiceError("too_large", str(error)) from None
    except SolveTimeout as error:
        raise ServiceError("timeout", str(error)) from None
    except WorkerDied as error:
        raise ServiceError("internal", str(error)) from None
    except SynthError as error:
        raise ServiceError("internal", str(error)) from None
    except MemoryError:
        raise ServiceError("internal", "the solver ran out of memory") from None
    log.info("%s: %s in %.3f s", request.spec.name or "spec", outcome.verdict, outcome.seconds)
    return SynthReply(verdict=outcome.verdict, seconds=outcome.seconds,
                      controller=outcome.controller, counterstrategy=outcome.counterstrategy,
                      candidates=outcome.candidates, core=outcome.core)


main = service_main(build, before=_start_fork_server)  # before Zenoh's threads exist
