"""Retrieval methods over one city's cells, side by side: one module each.

Methods (all return cell rows ranked best first, with scores):

``candidates``
    FAISS vector search with the self-only graph embedding of the query.
``rerank_all``
    The joint (cross-attention) model scores the query against every cell.
``rerank``
    ``candidates`` top-n (10, as the paper) re-ranked by the joint model.
``match``
    Structured label-and-relation matching (:mod:`gotpr.retrieval.match`), no learning.
``hybrid`` (the default of ``gotpr locate``)
    ``match``, BM25 over every node descriptor and ``candidates`` scores fused over
    all cells (z-scored, fixed weights;
    :class:`~gotpr.retrieval.methods.hybrid.HybridParams`). Optionally the top-n of
    the fusion re-ranked by the joint model (``model_weight > 0``).
``ged``
    Graph edit distance (networkx, per-pair timeout) over the ``match`` top-n
    candidates; GED over every cell is far too slow to be a method.
``bm25``
    Okapi BM25 over each cell's names and tag values: the keyword baseline.
``bm25_dir``
    ``bm25`` plus a compass bonus: a query object stated in a direction from the
    observer earns credit where a node sharing one of its words lies that way. The
    fair keyword baseline for descriptions that give directions.

The methods read a city through a :class:`gotpr.retrieval.retriever.Retriever`, as the
protocol :class:`~gotpr.retrieval.methods.pieces.Pieces` names it, so none imports the
Retriever; the list and the lookup by name are in
:mod:`~gotpr.retrieval.methods.registry`, what they share in
:mod:`~gotpr.retrieval.methods.base`, the hybrid fusion's weights in
:mod:`~gotpr.retrieval.methods.hybrid_params`, the BM25 documents in
:mod:`~gotpr.retrieval.methods.documents`.
"""
