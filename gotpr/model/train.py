"""Training and validation of the :class:`~gotpr.model.modules.GraphEmbedder`.

Two objectives are offered:

``"infonce"`` (default)
    Symmetric InfoNCE over the in-batch (text, map) pairs on the single
    embeddings, with a learned temperature, where off-diagonal pairs of the
    *same cell* (same ``group_id``) are masked out instead of being pushed
    apart (the authors' loss counted them as negatives). Plus a BCE matching
    loss for the cross head on every positive and on hard negatives: for each
    text the most similar in-batch map of another cell, and for each map the
    most similar text of another cell.
``"paper"``
    The paper's two terms: BCE on the head's matching probability (positives
    and one random in-batch negative per text) plus a cosine-similarity loss
    (``1 - cos`` on positives, ``max(0, cos)`` on negatives).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Hashable, Sequence
from dataclasses import asdict

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor

from gotpr.model.features import EncodedGraph, GraphBatchBuilder, LabelVecs
from gotpr.model.modules import GraphEmbedder, ModelConfig
from gotpr.scene.graph import SceneGraph

Pair = tuple[SceneGraph, SceneGraph, Hashable]
Progress = Callable[[int, int, float], None]
_LOSSES = ("infonce", "paper")


def _encode_pairs(
    builder: GraphBatchBuilder, pairs: Sequence[Pair]
) -> tuple[list[EncodedGraph], list[EncodedGraph], np.ndarray, list[int]]:
    """Encode texts and maps once (a map object shared by pairs is encoded once)."""
    texts = [builder.encode(t) for t, _, _ in pairs]
    by_id: dict[int, EncodedGraph] = {}
    maps = []
    for _, m, _ in pairs:
        if id(m) not in by_id:
            by_id[id(m)] = builder.encode(m)
        maps.append(by_id[id(m)])
    gid: dict[Hashable, int] = {}
    groups = np.array([gid.setdefault(g, len(gid)) for _, _, g in pairs], dtype=np.int64)
    first = {}
    for i, g in enumerate(groups):
        first.setdefault(int(g), i)
    return texts, maps, groups, [first[g] for g in range(len(gid))]


def _infonce_loss(
    model: GraphEmbedder, st, sm, et: Tensor, em: Tensor, groups: Tensor, hard: int
):
    n = et.shape[0]
    scale = model.logit_scale.exp().clamp(max=100.0)
    sims = scale * et @ em.T
    same = groups.unsqueeze(0) == groups.unsqueeze(1)
    eye = torch.eye(n, dtype=torch.bool)
    logits = sims.masked_fill(same & ~eye, float("-inf"))
    target = torch.arange(n)
    nce = 0.5 * (F.cross_entropy(logits, target) + F.cross_entropy(logits.T, target))
    with torch.no_grad():
        wrong = sims.detach().masked_fill(same, float("-inf"))
        k = min(hard, n - 1)
        # for text i: its k most similar maps of other cells; for map j: its k hardest texts
        t_val, t_map = wrong.topk(k, dim=1)
        m_val, m_text = wrong.topk(k, dim=0)
        t_ok, m_ok = torch.isfinite(t_val), torch.isfinite(m_val)
        rows = target.unsqueeze(1).expand(n, k)
        cols = target.unsqueeze(0).expand(k, n)
    a_index = torch.cat([target, rows[t_ok], m_text[m_ok]])
    b_index = torch.cat([target, t_map[t_ok], cols[m_ok]])
    labels = torch.zeros(a_index.numel())
    labels[:n] = 1.0
    logits_pair = model.score_states(st, sm, a_index, b_index, et, em)
    # positives and negatives weigh the same in total
    weight = torch.where(labels > 0, 0.5 / n, 0.5 / max(a_index.numel() - n, 1))
    bce = (F.binary_cross_entropy_with_logits(logits_pair, labels, reduction="none")
           * weight).sum()
    return nce + bce


def _paper_loss(model: GraphEmbedder, st, sm, et, em, groups: Tensor, gen: torch.Generator):
    n = et.shape[0]
    shift = torch.randint(1, max(n, 2), (n,), generator=gen)
    neg = (torch.arange(n) + shift) % n
    keep = groups[neg] != groups
    rows = torch.arange(n)[keep]
    neg = neg[keep]
    target = torch.arange(n)
    logits_pair = model.score_states(
        st, sm, torch.cat([target, rows]), torch.cat([target, neg]), et, em
    )
    labels = torch.cat([torch.ones(n), torch.zeros(rows.numel())])
    mat = F.binary_cross_entropy_with_logits(logits_pair, labels)
    cos_pos = (et * em).sum(-1)
    cos_neg = (et[rows] * em[neg]).sum(-1)
    sim = (1 - cos_pos).mean() + (cos_neg.clamp(min=0).mean() if rows.numel() else 0.0)
    return mat + sim


@torch.inference_mode()
def evaluate_recall(
    model: GraphEmbedder,
    builder: GraphBatchBuilder,
    pairs: Sequence[Pair],
    ks: Sequence[int] = (1, 5),
    rerank_top: int = 10,
    chunk: int = 256,
) -> dict[str, float]:
    """Recall of each text's cell among the distinct cells of ``pairs``.

    The database holds one map graph per ``group_id`` (the first seen). A
    query is a hit at ``k`` when its own cell ranks within the top ``k``:
    once by single-embedding cosine, once after re-ranking the top
    ``rerank_top`` candidates with the cross head (ranks below stay in
    cosine order, so re-ranked recall at ``k >= rerank_top`` is unchanged).

    Returns
    -------
    dict
        ``recall@k`` and ``rerank_recall@k`` for each ``k``, plus
        ``n_queries`` and ``n_cells``.
    """
    was_training = model.training
    model.eval()
    texts, maps, groups, first = _encode_pairs(builder, pairs)
    db = builder.collate([maps[i] for i in first])
    sm = model.states(db)
    em = model.single_from_states(sm)
    n_db = len(first)
    top = min(rerank_top, n_db)
    kmax = min(max(ks), n_db)
    truth = torch.from_numpy(groups)
    hits = {k: 0 for k in ks}
    rhits = {k: 0 for k in ks}
    for s in range(0, len(texts), chunk):
        tb = builder.collate(texts[s:s + chunk])
        st = model.states(tb)
        et = model.single_from_states(st)
        sims = et @ em.T
        order = torch.argsort(sims, dim=1, descending=True, stable=True)
        g = truth[s:s + chunk]
        cand = order[:, :top]
        a_index = torch.arange(cand.shape[0]).repeat_interleave(top)
        scores = model.score_states(st, sm, a_index, cand.reshape(-1), et, em).view(-1, top)
        reranked = torch.cat(
            [torch.gather(cand, 1, torch.argsort(scores, dim=1, descending=True, stable=True)),
             order[:, top:]], dim=1,
        )
        for k in ks:
            kk = min(k, kmax)
            hits[k] += int((order[:, :kk] == g[:, None]).any(1).sum())
            rhits[k] += int((reranked[:, :kk] == g[:, None]).any(1).sum())
    model.train(was_training)
    n = max(len(texts), 1)
    out: dict[str, float] = {}
    for k in ks:
        out[f"recall@{k}"] = hits[k] / n
        out[f"rerank_recall@{k}"] = rhits[k] / n
    out["n_queries"] = len(texts)
    out["n_cells"] = n_db
    return out


def _with_val_recall(model: GraphEmbedder, builder: GraphBatchBuilder,
                     val_pairs: Sequence[Pair] | None, record: dict) -> dict:
    """``record`` with the validation pairs' ``val_recall@1/5`` and
    ``val_rerank_recall@1/5`` added (unchanged without validation pairs)."""
    if val_pairs:
        metrics = evaluate_recall(model, builder, val_pairs)
        for key in ("recall@1", "recall@5", "rerank_recall@1", "rerank_recall@5"):
            record[f"val_{key}"] = metrics[key]
    return record


def _lr_lambda(total: int, warmup: int) -> Callable[[int], float]:
    def f(step: int) -> float:
        if step < warmup:
            return (step + 1) / warmup
        t = (step - warmup) / max(total - warmup, 1)
        return 0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * min(t, 1.0)))

    return f


def _epoch_order(rng: np.random.Generator, n: int, batch_size: int,
                 positions: np.ndarray | None) -> np.ndarray:
    """Pair order of one epoch: random, or with ``positions`` half in spatial tiles."""
    perm = rng.permutation(n)
    if positions is None:
        return perm
    near, rest = perm[: n // 2], perm[n // 2:]
    angle = rng.uniform(0, np.pi)
    along = positions[near] @ np.array([np.cos(angle), np.sin(angle)])
    across = positions[near] @ np.array([-np.sin(angle), np.cos(angle)])
    # 300 m tiles in a random orientation, read tile by tile: a batch of a dense city's
    # pairs covers a tile or two, its in-batch negatives the cells around its own
    order = np.lexsort((along, across, np.floor(along / 300.0), np.floor(across / 300.0)))
    return np.concatenate([near[order], rest])


def train_embedder(
    pairs: Sequence[Pair],
    label_vecs: LabelVecs,
    *,
    epochs: int = 10,
    batch_size: int = 128,
    lr: float = 2e-3,
    seed: int = 0,
    val_pairs: Sequence[Pair] | None = None,
    progress: Progress | None = None,
    loss: str = "infonce",
    config: ModelConfig | None = None,
    weight_decay: float = 1e-4,
    builder: GraphBatchBuilder | None = None,
    show_progress: bool = False,
    hard_negatives: int = 3,
    init: GraphEmbedder | None = None,
    max_seconds: float | None = None,
    positions: np.ndarray | None = None,
    validate: Callable[[GraphEmbedder], dict[str, float]] | None = None,
    keep_best: str | None = None,
    validate_first: bool = True,
) -> tuple[GraphEmbedder, list[dict]]:
    """Train a :class:`GraphEmbedder` on (text graph, map graph, group id) pairs.

    Parameters
    ----------
    pairs
        Training pairs; ``group_id`` names the cell, so that in-batch pairs
        of the same cell are never treated as negatives.
    label_vecs
        ``label_vecs(labels) -> (n, D)`` float32, L2-normalised rows.
    epochs, batch_size, lr, weight_decay
        AdamW with linear warm-up and cosine decay to 5% of ``lr``.
    seed
        Seeds model initialisation, dropout and batch order; the same inputs
        and seed give the same model and history.
    val_pairs
        If given, recall is measured after every epoch (see
        :func:`evaluate_recall`).
    progress
        ``progress(epoch, step, loss)`` after every optimiser step (epochs
        count from 1).
    loss
        ``"infonce"`` (default) or ``"paper"``; see the module docstring.
    config
        Model hyper-parameters; ``in_dim`` is taken from the label vectors.
    builder
        A :class:`GraphBatchBuilder` to reuse (its label cache); one is made
        from ``label_vecs`` otherwise.
    show_progress
        Show a tqdm bar per epoch.
    hard_negatives
        ``"infonce"`` only: hardest in-batch wrong cells per text (and
        wrong texts per map) that the cross head is trained to reject.
    init
        A model to continue training (fine-tuning) instead of a fresh one; its
        configuration wins over ``config``.
    max_seconds
        Stop after the epoch during which this much training time has passed (a wall
        clock cap; the history says how many epochs ran).
    positions
        ``(n_pairs, 2)`` east/north metres of each pair's cell (one frame per city, cities
        far apart). Given, half of the batches are tiles of neighbouring cells (a
        random orientation each epoch), so that the in-batch negatives include the
        neighbouring cells a query is most often confused with.
    validate
        ``validate(model) -> {name: value}``, called before the first epoch (history
        entry ``epoch`` 0) and after every epoch; its values go into the history (the
        development set's ``tune`` recall, :class:`gotpr.evaluate.dev_recall.TuneRecall`).
    keep_best
        With ``validate``: the history key to maximise; the returned model is the
        epoch (0 included) with its highest value, and the history says which
        (``best_epoch`` in every entry).
    validate_first
        With ``validate``: also measure the model before training (epoch 0); off when
        that figure is known already (the same ``init`` validated by an earlier run).

    Returns
    -------
    model, history
        The trained model in eval mode, and one dict per epoch with
        ``epoch``, ``loss``, ``seconds``, ``pairs_per_s`` and, with
        validation, ``val_recall@1/5`` and ``val_rerank_recall@1/5``.
    """
    if loss not in _LOSSES:
        raise ValueError(f"loss must be one of {_LOSSES}, got {loss!r}")
    if len(pairs) < 2:
        raise ValueError("need at least 2 training pairs")
    if batch_size < 2:
        raise ValueError("batch_size must be >= 2 (in-batch negatives)")
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    gen = torch.Generator().manual_seed(seed)
    # the node features follow the model: the init's, else the config's
    spec = init.config if init is not None else (config or ModelConfig())
    builder = builder or spec.builder(label_vecs)
    if builder.term_weight != spec.term_weight:
        raise ValueError(f"the builder's term_weight {builder.term_weight} is not the "
                         f"model's {spec.term_weight}")
    texts, maps, groups, _ = _encode_pairs(builder, pairs)
    base = config or ModelConfig(in_dim=builder.dim)
    if base.in_dim != builder.dim:
        base = ModelConfig(**{**asdict(base), "in_dim": builder.dim})
    if init is not None:
        if init.config.in_dim != builder.dim:
            raise ValueError(f"init model expects {init.config.in_dim}-d label vectors, "
                             f"the builder gives {builder.dim}-d")
        model = init
    else:
        model = GraphEmbedder(base)
    model.train()
    started = time.perf_counter()
    opt = torch.optim.AdamW(model.parameters(), lr=lr, weight_decay=weight_decay)
    steps_per_epoch = max(len(pairs) // batch_size, 1)
    total = steps_per_epoch * epochs
    sched = torch.optim.lr_scheduler.LambdaLR(opt, _lr_lambda(total, max(total // 20, 1)))
    history: list[dict] = []
    best: tuple[float, int, dict] | None = None

    def _validated(record: dict) -> dict:
        nonlocal best
        if validate is None:
            return record
        t_val = time.perf_counter()
        record.update(validate(model))
        record["validate_seconds"] = time.perf_counter() - t_val
        if keep_best is not None:
            if keep_best not in record:
                raise ValueError(f"keep_best {keep_best!r} is not a validation key "
                                 f"({sorted(record)})")
            value = float(record[keep_best])
            if best is None or value > best[0]:
                best = (value, record["epoch"],
                        {k: v.detach().clone() for k, v in model.state_dict().items()})
        return record

    if validate is not None and validate_first:
        record = {"epoch": 0, "loss": float("nan"), "seconds": 0.0, "pairs_per_s": 0.0}
        history.append(_validated(_with_val_recall(model, builder, val_pairs, record)))
    for epoch in range(1, epochs + 1):
        perm = _epoch_order(rng, len(pairs), batch_size, positions)
        batches = [perm[i * batch_size:(i + 1) * batch_size] for i in range(steps_per_epoch)]
        if positions is not None:  # tile and random batches interleaved
            batches = [batches[i] for i in rng.permutation(len(batches))]
        n_seen = sum(len(b) for b in batches)
        if show_progress:
            from tqdm.auto import tqdm

            batches = tqdm(batches, desc=f"epoch {epoch}/{epochs}", leave=False)
        t0 = time.perf_counter()
        losses = []
        for step, idx in enumerate(batches, start=1):
            tb = builder.collate([texts[i] for i in idx])
            mb = builder.collate([maps[i] for i in idx])
            g = torch.from_numpy(groups[idx])
            st, sm = model.states(tb), model.states(mb)
            et, em = model.single_from_states(st), model.single_from_states(sm)
            if loss == "infonce":
                value = _infonce_loss(model, st, sm, et, em, g, hard_negatives)
            else:
                value = _paper_loss(model, st, sm, et, em, g, gen)
            opt.zero_grad(set_to_none=True)
            value.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
            opt.step()
            sched.step()
            losses.append(float(value.detach()))
            if progress is not None:
                progress(epoch, step, losses[-1])
        seconds = time.perf_counter() - t0
        record = {
            "epoch": epoch,
            "loss": float(np.mean(losses)),
            "seconds": seconds,
            "pairs_per_s": n_seen / max(seconds, 1e-9),
        }
        history.append(_validated(_with_val_recall(model, builder, val_pairs, record)))
        if max_seconds is not None and time.perf_counter() - started > max_seconds:
            break
    if best is not None:
        model.load_state_dict(best[2])
        for record in history:
            record["best_epoch"] = best[1]
    model.eval()
    return model, history
