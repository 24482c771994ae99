"""What keeps ``gotpr serve`` up under abuse: request budgets, hang-ups, slow clients.

- :func:`run_budgeted` runs a request's work in the thread pool under a
  :class:`gotpr.cancel.Token`: the token is cancelled when the request's time budget
  is spent or its client hangs up, and the work (GED pairs, joint-model batches, the
  wait for the city's lock) stops at its next :func:`gotpr.cancel.check`. The client
  gets a 503 at the deadline even if the work has not reached a check yet.
- :class:`HeadTimeoutProtocol` closes a connection whose request line and headers are
  not complete within a few seconds (uvicorn has no such limit of its own), so
  half-sent requests cannot hold the server's connections.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import TypeVar

import anyio
import anyio.to_thread
from starlette.requests import Request
from uvicorn.protocols.http.h11_impl import H11Protocol

from gotpr import cancel

T = TypeVar("T")

#: Methods that cost seconds per request; served only with ``gotpr serve --allow-heavy``.
HEAVY_METHODS = frozenset({"ged", "rerank_all"})

#: Seconds a request may take by default (``gotpr serve --request-budget``).
DEFAULT_BUDGET_S = 10.0

#: Seconds a client has to send its request line and headers.
HEAD_TIMEOUT_S = 5.0

#: Seconds uvicorn waits for running requests at shutdown.
SHUTDOWN_TIMEOUT_S = 5.0


class OverBudget(Exception):  # noqa: N818
    """The request's work did not finish within its budget (answered with 503)."""


async def run_budgeted(request: Request, work: Callable[[cancel.Token], T],
                       budget_s: float) -> T:
    """``work(token)`` in a worker thread, cancelled at ``budget_s`` or when the client
    of ``request`` disconnects.

    Raises
    ------
    OverBudget
        The budget ran out.
    gotpr.cancel.Cancelled
        The client went away (no one is left to answer).
    """
    token = cancel.Token(budget_s)

    def run() -> T:
        with cancel.scope(token):
            return work(token)

    async def watch() -> None:
        while not token.cancelled:
            if await request.is_disconnected():
                token.cancel("the client went away")
                return
            await anyio.sleep(0.1)

    result: list = []
    error: list[BaseException] = []
    async with anyio.create_task_group() as group:
        group.start_soon(watch)
        with anyio.move_on_after(budget_s):
            # Abandoned at the deadline: the thread stops at its next check of the token.
            try:
                result.append(await anyio.to_thread.run_sync(run, abandon_on_cancel=True))
            except Exception as exc:  # noqa: BLE001  raised below, outside the task group
                error.append(exc)
        finished = bool(result or error)
        token.cancel("done" if finished else f"over its time budget of {budget_s:g} s")
        group.cancel_scope.cancel()
    gone = token.reason == "the client went away"
    # The work itself may be the one that saw the budget run out (a check inside it).
    if error and not (isinstance(error[0], cancel.Cancelled) and not gone):
        raise error[0]
    if result:
        return result[0]
    if gone:
        raise cancel.Cancelled(token.reason)
    raise OverBudget(f"the request took longer than its budget of {budget_s:g} s; "
                     "try a cheaper method or a smaller k")


class HeadTimeoutProtocol(H11Protocol):
    """uvicorn's h11 protocol with a limit on the time to receive a request's head."""

    head_timeout_s = HEAD_TIMEOUT_S

    def connection_made(self, transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._head_timer: asyncio.TimerHandle | None = None
        self._arm_head_timer()

    def _arm_head_timer(self) -> None:
        if self._head_timer is None:
            self._head_timer = self.loop.call_later(self.head_timeout_s, self._head_timed_out)

    def _disarm_head_timer(self) -> None:
        if self._head_timer is not None:
            self._head_timer.cancel()
            self._head_timer = None

    def _waiting_for_head(self) -> bool:
        return self.cycle is None or self.cycle.response_complete

    def data_received(self, data: bytes) -> None:
        if self._waiting_for_head():
            self._arm_head_timer()  # a keep-alive connection's next request starts
        super().data_received(data)
        if not self._waiting_for_head():
            self._disarm_head_timer()

    def _head_timed_out(self) -> None:
        self._head_timer = None
        if self._waiting_for_head() and not self.transport.is_closing():
            self.transport.close()

    def connection_lost(self, exc) -> None:
        self._disarm_head_timer()
        super().connection_lost(exc)

    def on_response_complete(self) -> None:
        super().on_response_complete()
        # The keep-alive timer closes an idle connection; the head timer starts with data.
        self._disarm_head_timer()
