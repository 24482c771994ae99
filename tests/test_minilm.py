"""The numpy MiniLM encoder against sentence-transformers on the packaged model."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from gotpr.errors import LabelModelError
from gotpr.labels import minilm as M
from gotpr.labels import sentence_model as S
from gotpr.labels import vectors as V
from gotpr.labels.minilm import MiniLMEncoder, load_minilm
from gotpr.numeric import erf, gelu

# Longer than max_seq_length (256) in WordPiece tokens, so truncation decides.
LONG_TEXT = " ".join(
    f"the old {w} near the tram stop and the bakery" for w in ("church", "bank", "school") * 12
)

LABELS = [
    "bus stop",
    "Sparkasse",
    "St. Mary's church",
    "Karl-Wilhelm-Straße",
    "Café Müller",
    "",
    "   ",
    "a",
    "fast_food",
    "McDonald's",
    "Zürich Hauptbahnhof",
    "東京タワー",
    "the small playground behind the primary school, next to the car park on the corner",
    "a red brick church with a tall clock tower facing the market square",
    LONG_TEXT,
    "bus stop",
    "Sparkasse",
]


@pytest.fixture(scope="module")
def encoder() -> MiniLMEncoder:
    return load_minilm()


@pytest.fixture(scope="module")
def reference():
    """sentence-transformers' vectors, the function the numpy encoder must equal."""
    model = S.load_sentence_model()

    def encode(texts: list[str]) -> np.ndarray:
        return model.encode(
            texts, convert_to_numpy=True, normalize_embeddings=True, show_progress_bar=False
        )

    return encode


@pytest.mark.slow  # the sentence-transformers reference (torch)
def test_equals_sentence_transformers(encoder, reference):
    ours = encoder.encode(LABELS)
    theirs = reference(LABELS)
    assert ours.dtype == np.float32
    assert ours.shape == (len(LABELS), V.DIM) == theirs.shape
    assert np.abs(ours - theirs).max() < 1e-5
    assert (ours * theirs).sum(axis=1).min() > 0.99999
    np.testing.assert_allclose(np.linalg.norm(ours, axis=1), 1.0, atol=1e-6)


def test_long_text_is_truncated_to_max_seq_length(encoder):
    assert encoder.max_seq_length == 256
    assert len(LONG_TEXT.split()) > 256  # every word is at least one token
    assert len(encoder.tokenizer.encode(LONG_TEXT).ids) == 256
    longer = LONG_TEXT + " and a completely different ending about a harbour crane"
    a, b = encoder.encode([LONG_TEXT, longer])
    np.testing.assert_allclose(a, b, atol=1e-6)


def test_duplicates_get_equal_rows(encoder):
    out = encoder.encode(["bus stop", "kiosk", "bus stop"])
    np.testing.assert_allclose(out[0], out[2], atol=1e-6)
    assert (out[0] @ out[1]) < 0.99


def test_order_preserved_with_mixed_lengths(encoder):
    texts = [LABELS[12], "a", LONG_TEXT, "bus stop", "", "St. Mary's church", "Café Müller"]
    together = encoder.encode(texts, batch_size=3)
    alone = np.stack([encoder.encode([t])[0] for t in texts])
    np.testing.assert_allclose(together, alone, atol=1e-6)
    backwards = encoder.encode(texts[::-1], batch_size=3)
    np.testing.assert_allclose(backwards, together[::-1], atol=1e-6)


@pytest.fixture(scope="module")
def baseline(encoder) -> np.ndarray:
    return encoder.encode(LABELS)


@pytest.mark.parametrize("batch_size", [1, 2, 5, 64, 1000])
def test_batch_size_does_not_change_vectors(encoder, baseline, batch_size):
    np.testing.assert_allclose(encoder.encode(LABELS, batch_size=batch_size), baseline, atol=1e-6)


def test_batches_bound_texts_and_padded_tokens():
    rng = np.random.default_rng(0)
    lengths = sorted(int(v) for v in rng.integers(2, 257, size=3000))
    runs = M._batches(lengths, batch_size=100)
    assert [i for run in runs for i in range(len(lengths))[run]] == list(range(len(lengths)))
    for run in runs:
        texts = run.stop - run.start
        assert 1 <= texts <= 100
        assert texts == 1 or texts * lengths[run.stop - 1] <= M._MAX_PADDED_TOKENS
    assert M._batches([], batch_size=8) == []


@pytest.mark.slow  # the sentence-transformers reference (torch)
def test_padded_token_bound_splits_a_call(encoder, reference, monkeypatch):
    monkeypatch.setattr(M, "_MAX_PADDED_TOKENS", 24)  # a few short labels per pass
    texts = LABELS + [f"shop number {i}" for i in range(20)]
    ours = encoder.encode(texts, batch_size=1000)
    assert np.abs(ours - reference(texts)).max() < 1e-5


def test_empty_input_and_bad_batch_size(encoder):
    out = encoder.encode([])
    assert out.shape == (0, V.DIM) and out.dtype == np.float32
    with pytest.raises(ValueError, match="batch_size"):
        encoder.encode(["x"], batch_size=0)


def test_loader_is_cached_per_folder():
    assert load_minilm() is load_minilm()
    assert load_minilm(str(S.model_path())) is load_minilm()


def test_erf_and_gelu_accuracy():
    xs = np.linspace(-12.0, 12.0, 48001, dtype=np.float32)
    exact_erf = np.array([math.erf(v) for v in xs.astype(np.float64)])
    exact_gelu = np.array([0.5 * v * (1 + math.erf(v / math.sqrt(2))) for v in xs.astype(float)])
    assert erf(xs).dtype == np.float32 and gelu(xs).dtype == np.float32
    assert np.abs(erf(xs) - exact_erf).max() < 1e-6
    # A few float32 ulps of max(1, |x|): the GELU input's own precision.
    assert (np.abs(gelu(xs) - exact_gelu) / np.maximum(1.0, np.abs(xs))).max() < 3e-7
    assert gelu(np.array([-1e4, 0.0, 1e4], dtype=np.float32)).tolist() == [0.0, 0.0, 1e4]


def test_encoding_imports_no_torch():
    code = (
        "import sys\n"
        "from gotpr.labels.minilm import load_minilm\n"
        "vecs = load_minilm().encode(['a kiosk', 'bus stop'])\n"
        "assert vecs.shape == (2, 384), vecs.shape\n"
        "heavy = ('torch', 'transformers', 'sentence_transformers')\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in heavy))\n"
    )
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def _model_copy(tmp_path, skip: str = ""):
    """The packaged model folder as symlinks (the 87 MiB weights are not copied)."""
    src = S.model_path()
    dst = tmp_path / "model"
    (dst / "1_Pooling").mkdir(parents=True)
    for rel in ("config.json", "tokenizer.json", "model.safetensors",
                "sentence_bert_config.json", "1_Pooling/config.json"):
        if rel != skip:
            (dst / rel).symlink_to(src / rel)
    return dst


@pytest.mark.parametrize("missing", ["tokenizer.json", "model.safetensors", "config.json"])
def test_missing_file_is_a_label_model_error(tmp_path, missing):
    folder = _model_copy(tmp_path, skip=missing)
    with pytest.raises(LabelModelError, match=missing.replace(".", r"\.")):
        MiniLMEncoder.from_folder(folder)


def _rewrite(folder, rel: str, **changes) -> None:
    path = folder / rel
    data = json.loads(path.read_text(encoding="utf-8"))
    path.unlink()  # a symlink: write a changed copy, never the packaged file
    path.write_text(json.dumps({**data, **changes}), encoding="utf-8")


def test_config_that_disagrees_with_weights_is_refused(tmp_path):
    folder = _model_copy(tmp_path)
    _rewrite(folder, "config.json", intermediate_size=1024)
    with pytest.raises(LabelModelError, match="intermediate.dense.weight.*shape"):
        MiniLMEncoder.from_folder(folder)


def test_extra_layer_in_config_is_refused(tmp_path):
    folder = _model_copy(tmp_path)
    _rewrite(folder, "config.json", num_hidden_layers=7)
    with pytest.raises(LabelModelError, match=r"encoder\.layer\.6\..* missing"):
        MiniLMEncoder.from_folder(folder)


def test_unsupported_pooling_or_activation_is_refused(tmp_path):
    folder = _model_copy(tmp_path)
    _rewrite(folder, "1_Pooling/config.json", pooling_mode_cls_token=True)
    with pytest.raises(LabelModelError, match="mean pooling"):
        MiniLMEncoder.from_folder(folder)
    shutil.rmtree(folder)
    folder = _model_copy(tmp_path)
    _rewrite(folder, "config.json", hidden_act="relu")
    with pytest.raises(LabelModelError, match="hidden_act"):
        MiniLMEncoder.from_folder(folder)


def test_corrupt_weights_are_a_label_model_error(tmp_path):
    folder = _model_copy(tmp_path)
    (folder / "model.safetensors").unlink()
    (folder / "model.safetensors").write_bytes(b"not a safetensors file")
    with pytest.raises(LabelModelError, match="weights"):
        MiniLMEncoder.from_folder(folder)
