"""Labels: normalisation, vectors, similarity (below ``model/`` and ``retrieval/``).

:mod:`~gotpr.labels.normalize`
    Spelling normalisation of a label.
:mod:`~gotpr.labels.sentence_model`
    Where the packaged sentence model's files are; the sentence-transformers reference.
:mod:`~gotpr.labels.minilm`
    That model in numpy (no torch import).
:mod:`~gotpr.labels.vectors`
    :class:`~gotpr.labels.vectors.LabelVectors`: label vectors with a Parquet cache.
:mod:`~gotpr.labels.lexical`
    String similarity of normalised labels and how it joins the cosine.
:mod:`~gotpr.labels.lexicon`
    :class:`~gotpr.labels.lexicon.TermLexicon`: a city's term rows, built with the index.
:mod:`~gotpr.labels.similarity`
    :class:`~gotpr.labels.similarity.Similarity`: the per-city similarity a query reads.
"""
