"""Reading a built city's parts for :meth:`gotpr.retrieval.retriever.Retriever.open`: its
graphs, label vectors and similarity with the city's own rules, and, when a method needs
them, the cell index, the node-feature builder and the embedder (the numpy query encoder
the index exported, the torch model loaded on first use)."""

from __future__ import annotations

import functools
from pathlib import Path

from gotpr.errors import NotBuiltError
from gotpr.labels.lexicon import TERM_LEXICAL_FILE, TermLexicon
from gotpr.labels.similarity import Similarity
from gotpr.labels.vectors import LabelVectors
from gotpr.model.query_encoder import FILE_NAME as QUERY_ENCODER_FILE
from gotpr.retrieval.kinds import kinds_apart
from gotpr.retrieval.paths import (
    checkpoint_path,
    index_dir,
    index_term_weight,
    label_vectors_path,
    recorded_checkpoint,
    require_cell_index,
)
from gotpr.retrieval.vocabulary import english_words, name_columns
from gotpr.scene.citygraphs import CityGraphs
from gotpr.threads import apply_to_torch


def open_parts(city_name: str, root: Path | None, *, checkpoint: str | None,
               need_model: bool) -> dict:
    """The keyword arguments of :class:`~gotpr.retrieval.retriever.Retriever` for a built
    city (the caller pins its generation).

    Raises
    ------
    NotBuiltError
        Naming the asset to materialize when a table or artifact is missing.
    """
    city = CityGraphs.load(city_name, root)
    # Read-only: the query path never writes the warehouse (unseen labels stay in memory).
    vectors = LabelVectors(label_vectors_path(city_name, root), read_only=True)
    builder = index = encoder = model = load_model = None
    if need_model:
        from gotpr.model.features import GraphBatchBuilder
        from gotpr.retrieval.index import open_index

        directory = require_cell_index(city_name, root)
        if checkpoint is None:  # the index's own, found again if the checkout moved
            recorded = recorded_checkpoint(directory)
            ckpt = recorded or checkpoint_path()
        else:
            ckpt = checkpoint_path(checkpoint)
            try:
                recorded = recorded_checkpoint(directory)
            except NotBuiltError:  # gone: the given checkpoint is another model
                recorded = None
        if not ckpt.exists():
            raise NotBuiltError(f"no embedder checkpoint at {ckpt}; materialize 'embedder'")
        # the node features the index was built with (map graphs re-ranked at query
        # time read the same; parsed text has no terms, so queries read labels)
        builder = GraphBatchBuilder(vectors.vectors, term_weight=index_term_weight(directory))
        index = open_index(directory)
        exported = directory / QUERY_ENCODER_FILE
        same_model = checkpoint is None or (
            recorded is not None and recorded.resolve() == ckpt.resolve())
        if same_model and exported.is_file():
            from gotpr.model.query_encoder import QueryEncoder

            encoder = QueryEncoder.load(exported)
            load_model = functools.partial(load_model_from, ckpt)
        else:  # an older index, or another model than the one it records
            model = load_model_from(ckpt)
            builder = model.config.builder(vectors.vectors)
    sim = Similarity(vectors, city.terms)
    sim.use_lexicon(TermLexicon.load(index_dir(city_name, root) / TERM_LEXICAL_FILE))
    names = name_columns(city)
    sim.forgive_names(names, english_words())
    sim.street_cores(names)
    sim.names_by_name(city.term_is_name)
    sim.streets_apart(city.term_is_name)
    sim.separate_kinds(kinds_apart(city))
    return {"city": city, "sim": sim, "model": model, "builder": builder, "index": index,
            "query_encoder": encoder, "load_model": load_model}


def load_model_from(checkpoint: Path):
    """The torch embedder of ``checkpoint``, under the thread count an entry point set."""
    import torch

    from gotpr.model.checkpoint import load_checkpoint

    # Loaded on first use, maybe inside a caller's inference_mode block: parameters made
    # there would be inference tensors, which the stacked-weight cache cannot version.
    with torch.inference_mode(False):
        model = load_checkpoint(checkpoint)[0]
    apply_to_torch(torch)  # the thread count an entry point asked for, if any
    return model
