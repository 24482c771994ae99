"""Thread settings for query-time inference, decided by the entry points.

A query scores a few small graphs, where BLAS and torch thread pools only add hand-offs,
and on a machine shared with other work their spinning pools starve each other. The
processes that answer queries one at a time (``gotpr locate``, ``gotpr serve``, the
evaluation, the benchmarks) therefore call :func:`single_thread_inference` once, at
their start. Library code never changes process-wide settings on its own: a
:class:`gotpr.retrieval.retriever.Retriever` opened inside someone else's program
leaves their thread pools alone.

torch is not imported here (a one-off query that needs no joint model must not pay
for it): the request is remembered, applied at once if torch is already loaded, and
otherwise by :func:`apply_to_torch` where the joint model is loaded.
"""

from __future__ import annotations

import sys

_torch_threads: int | None = None


def single_thread_inference() -> None:
    """One BLAS thread now, and one torch thread now or when torch's model loads."""
    from threadpoolctl import threadpool_limits

    global _torch_threads
    threadpool_limits(1, "blas")
    _torch_threads = 1
    torch = sys.modules.get("torch")
    if torch is not None:
        apply_to_torch(torch)


def apply_to_torch(torch) -> None:
    """Give the torch module the thread count an entry point asked for (if any)."""
    if _torch_threads is not None:
        torch.set_num_threads(_torch_threads)
