"""One synthesis in a child process, killed at its deadline.

The solver checks its deadline between parsing steps, BDD operations and fixpoint iterations,
but a single CUDD call (a conjunction that blows up, a reordering) cannot be interrupted from
Python, and it holds the interpreter. So a request runs in a child process: the caller gets the
child's value or the exception it raised, or, once ``limit_s + grace_s`` have passed, the child
is killed (SIGKILL) and the caller gets ``SolveTimeout``. A child that dies without answering
(out of memory, a crash) gives ``WorkerDied``. Nothing of the child outlives the call.

``specrepair synth`` forks itself (it has no threads); the service, whose Zenoh session runs
threads, takes its children from a fork server started before the session (``fork_server``),
which has the solver imported already, so that a child starts in a few tens of milliseconds.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import resource
import select
import signal
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, TypeVar

from services.synth.errors import SolveTimeout, SynthError

if TYPE_CHECKING:
    from multiprocessing.context import BaseContext

    from common.messages import SynthRequest
    from common.synthesis import SynthOutcome

T = TypeVar("T")

GRACE_S = 0.5  # after the limit, for the solver to stop itself before it is killed


class WorkerDied(SynthError):
    """The child process ended without an answer."""

    def __init__(self, exitcode: int | None):
        self.exitcode = exitcode
        how = (f"was killed by signal {-exitcode}" if exitcode is not None and exitcode < 0
               else f"exited with status {exitcode}")
        super().__init__(f"the solver process {how} before it answered")

    def __reduce__(self):
        return (type(self), (self.exitcode,))


def run_in_child(job: Callable[..., T], *args: Any, limit_s: float, grace_s: float = GRACE_S,
                 context: BaseContext | None = None, memory_bytes: int | None = None,
                 orderings: Sequence[str] = ()) -> T:
    """``job(*args)`` in a child process, at most ``memory_bytes`` of address space; its value,
    or its exception raised here, or ``SolveTimeout`` once ``limit_s + grace_s`` have passed
    (the child is killed then).

    The child is forked from this process (which must have no other threads), or started by
    ``context`` (a multiprocessing context, such as ``fork_server()``'s, whose child keeps its
    own ordering). Forked, with ``orderings`` (``cudd.ORDERINGS``), one child runs the job per
    variable-ordering style, all at once: the first answer, value or exception, is taken and the
    other children are killed. A child that dies is passed over while another may still answer.
    """
    if context is None:
        return _forked(job, args, limit_s + grace_s, limit_s, memory_bytes,
                       tuple(orderings) or (None,))
    if orderings:
        raise ValueError("orderings are for forked children, not a multiprocessing context")
    receive, send = context.Pipe(duplex=False)
    child = context.Process(target=_child_main, args=(send, memory_bytes, job, args),
                            daemon=True, name="specrepair-synth-worker")
    child.start()
    send.close()
    try:
        if not receive.poll(limit_s + grace_s):
            raise _killed(limit_s)
        try:
            status, value = receive.recv()
        except EOFError:
            child.join(5.0)
            raise WorkerDied(child.exitcode) from None
    finally:
        receive.close()
        if child.is_alive():
            child.kill()
        child.join()
    if status == "error":
        raise value
    return value


def _killed(limit_s: float) -> SolveTimeout:
    return SolveTimeout(limit_s, "a step that could not stop itself; the solver process was"
                        " killed")


def _forked(job: Callable, args: tuple, wait_s: float, limit_s: float,
            memory_bytes: int | None, orderings: tuple[str | None, ...]):
    """``run_in_child`` by ``os.fork``: cheaper to start than multiprocessing (no import); one
    child per ordering (None: the process's own)."""
    parent = os.getpid()
    children: dict[int, tuple[int, list[bytes]]] = {}  # read end: child's pid, what it sent
    try:
        for ordering in orderings:
            read_end, write_end = os.pipe()
            pid = os.fork()
            if pid == 0:  # the child: never returns
                _end_with(parent)
                for other in [read_end, *children]:
                    os.close(other)
                try:
                    if ordering is not None:
                        from services.synth import cudd
                        cudd.use_ordering(ordering)
                    with os.fdopen(write_end, "wb") as out:
                        _child_main(_PipeWriter(out), memory_bytes, job, args)
                finally:
                    os._exit(0)
            os.close(write_end)
            children[read_end] = (pid, [])
        answer = _first_answer(children, time.monotonic() + wait_s, limit_s)
    finally:
        for read_end, (pid, _) in children.items():
            os.close(read_end)
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)  # (the one that answered is ending already)
        exit_codes = [os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
                      for pid, _ in children.values()]
    if answer is None:  # every child died by itself (a zombie keeps its own exit status)
        raise WorkerDied(exit_codes[-1])
    status, value = pickle.loads(answer)
    if status == "error":
        raise value
    return value


def _first_answer(children: dict[int, tuple[int, list[bytes]]], end: float, limit_s: float
                  ) -> bytes | None:
    """The first whole answer on the children's pipes (a child closes its end once all is
    sent), or None when every child closed its end without one (it died)."""
    waiting = set(children)
    while waiting:
        remaining = end - time.monotonic()
        ready = select.select(list(waiting), [], [], remaining)[0] if remaining > 0 else []
        if not ready:
            raise _killed(limit_s)
        for read_end in ready:
            chunks = children[read_end][1]
            chunk = os.read(read_end, 1 << 20)
            if chunk:
                chunks.append(chunk)
                continue
            if chunks:
                return b"".join(chunks)
            waiting.discard(read_end)
    return None


def _end_with(parent: int) -> None:
    """Have the kernel kill this process when its parent ends (a caller killed with SIGKILL
    must not leave its solver running to the time limit)."""
    import ctypes
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):  # not Linux: the time limit still ends it
        return
    if os.getppid() != parent:  # the parent ended before the request took effect
        os._exit(1)


_PR_SET_PDEATHSIG = 1


class _PipeWriter:
    """The ``send`` of a multiprocessing connection, on a plain pipe."""

    def __init__(self, out):
        self.out = out

    def send(self, value: object) -> None:
        self.out.write(pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL))

    def close(self) -> None:
        self.out.flush()


def _child_main(send, memory_bytes: int | None, job: Callable, args: tuple) -> None:
    if memory_bytes:
        resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))
    try:
        result = ("ok", job(*args))
    except BaseException as error:  # every failure goes back to the caller, which raises it
        result = ("error", error)
    try:
        send.send(result)
    except Exception as error:  # an answer or error that cannot be pickled
        send.send(("error", SynthError(f"the solver's answer could not be sent back:"
                                       f" {type(error).__name__}: {error}")))
    finally:
        send.close()


def solve_request(request: SynthRequest) -> SynthOutcome:
    """The outcome of one ``SynthRequest`` (what the service's worker runs)."""
    from services.synth.core import synthesize
    return synthesize(
        request.spec, init_state=request.init_state, want_strategy=request.want_strategy,
        want_counterstrategy=request.want_counterstrategy, mine=request.mine,
        rejected=request.rejected, time_limit_s=request.time_limit_s)


def fork_server() -> BaseContext:
    """The fork-server context, its server started now with the solver imported in it."""
    import multiprocessing
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload([
        "common.messages", "services.synth.core", "services.synth.strategy",
        "services.synth.counterstrategy", "services.synth.mining", "services.synth.cores",
        "services.synth.worker"])
    warm = context.Process(target=_nothing, daemon=True)
    warm.start()
    warm.join()
    return context


def _nothing() -> None:
    pass
