"""Building a city's cell index: embed every cell, save the FAISS index with the query
encoder and the term lexicon attached."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gotpr.labels.lexicon import TERM_LEXICAL_FILE, TermLexicon
from gotpr.labels.normalize import normalize_label
from gotpr.labels.vectors import LabelVectors
from gotpr.model.query_encoder import FILE_NAME as QUERY_ENCODER_FILE
from gotpr.retrieval.paths import (
    checkpoint_path,
    checkpoint_record,
    file_sha256,
    index_dir,
    label_vectors_path,
)
from gotpr.retrieval.retriever import Retriever
from gotpr.scene.citygraphs import CityGraphs
from gotpr.store import generations, warehouse


def build_cell_index(city_name: str, root: Path | None = None,
                     checkpoint: str | None = None) -> dict:
    """Embed every cell of a built city and save its FAISS index; returns a summary."""
    # torch loads only when an index is built (importing this module stays cheap).
    from gotpr.model.checkpoint import load_checkpoint
    from gotpr.model.query_encoder import QueryEncoder
    from gotpr.retrieval.faiss_index import CellIndex

    graphs = CityGraphs.load(city_name, root)
    vectors = LabelVectors(label_vectors_path(city_name, root))
    ckpt = checkpoint_path(checkpoint).resolve()
    # Publishing checks that the index belongs to exactly the cells of its generation.
    cells = generations.cells_fingerprint(
        warehouse.partition_file("cells", city_name, root))
    net, _ = load_checkpoint(ckpt)
    retriever = Retriever(graphs, None, model=net, builder=net.config.builder(vectors.vectors))
    cell_vecs = retriever.cell_vectors()
    vectors.save()
    index = CellIndex.build(cell_vecs.astype(np.float32), graphs.cell_ids)
    directory = index_dir(city_name, root)
    lexicon = TermLexicon.build([normalize_label(t) for t in graphs.terms], graphs.term_df)
    built_with = {"checkpoint": checkpoint_record(ckpt),
                  "checkpoint_sha256": file_sha256(ckpt), "cells_fingerprint": cells}
    if net.config.term_weight:  # node features of version 2 (see ModelConfig.term_weight)
        built_with["term_weight"] = net.config.term_weight
    index.save(directory, built_with=built_with,
               attachments={QUERY_ENCODER_FILE: QueryEncoder.from_model(net).to_bytes(),
                            TERM_LEXICAL_FILE: lexicon.to_bytes()})
    size = sum(p.stat().st_size for p in directory.iterdir())
    return {"cells": len(graphs), "kind": index.meta()["kind"], "dim": int(cell_vecs.shape[1]),
            "bytes": size, "path": str(directory)}
