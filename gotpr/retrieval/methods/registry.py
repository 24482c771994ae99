"""The registry of retrieval methods: every method's name, in the order tables and the CLI
list them, and the lookup by name.

Explicit (one instance per method module, listed here) rather than registered by a
decorator on import, so the order is written down once and nothing depends on which
module happened to be imported first.
"""

from __future__ import annotations

from gotpr.errors import GotprError
from gotpr.retrieval.methods.base import Method
from gotpr.retrieval.methods.bm25 import Bm25
from gotpr.retrieval.methods.bm25_dir import Bm25Dir
from gotpr.retrieval.methods.candidates import Candidates
from gotpr.retrieval.methods.ged import Ged
from gotpr.retrieval.methods.hybrid import Hybrid
from gotpr.retrieval.methods.match import Match
from gotpr.retrieval.methods.rerank import Rerank
from gotpr.retrieval.methods.rerank_all import RerankAll

_REGISTRY: dict[str, Method] = {how.name: how for how in (
    Candidates(), Rerank(), RerankAll(), Match(), Hybrid(), Ged(), Bm25(), Bm25Dir())}

#: Every method's name, in the order tables and the CLI list them.
METHODS = tuple(_REGISTRY)
#: The methods that need the embedder and the cell index.
MODEL_METHODS = frozenset(name for name, how in _REGISTRY.items() if how.needs_model)


def method_named(name: str) -> Method:
    """The registered :class:`Method` called ``name``.

    Raises
    ------
    GotprError
        For a name not in :data:`METHODS`, listing them.
    """
    how = _REGISTRY.get(name) if isinstance(name, str) else None
    if how is None:
        shown = name[:40] if isinstance(name, str) else name  # a request may send anything
        raise GotprError(f"unknown method {shown!r}; choose from {', '.join(METHODS)}")
    return how
