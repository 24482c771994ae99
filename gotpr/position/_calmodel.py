"""The calibrator: its model, its prediction and its file.

Private to :mod:`gotpr.position.calibration` (which re-exports it): :class:`Calibrator`
fits one logistic regression on given features, predicts, and saves and loads the JSON
file (format ``gotpr-confidence/1``) at :func:`default_path`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gotpr import settings
from gotpr.errors import GotprError
from gotpr.position._calfeatures import hits, matrix, raw_name
from gotpr.position._callogistic import logistic, sigmoid, standardiser
from gotpr.store.atomic import atomic_file

#: The file's name in the models folder (``$GOTPR_MODELS`` or ``models/``).
DEFAULT_FILE = "confidence.json"
#: What the probability is of; stored in the file so that a reader knows.
TARGET = "P(top answer within 25 m of the spot)"
_FORMAT = "gotpr-confidence/1"


def default_path() -> Path:
    """The committed calibrator: ``models/confidence.json`` (or under ``$GOTPR_MODELS``)."""
    return settings.models_dir() / DEFAULT_FILE


@dataclass
class Calibrator:
    """Logistic regression ``sigmoid(b + w . (x - mean) / scale)`` on named features.

    Attributes
    ----------
    features
        Feature names, in the order of ``coef``; ``log1p(name)`` is the log of one
        plus the answer's feature ``name``.
    mean, scale
        Standardisation fitted with the coefficients.
    coef, intercept
        The model on the standardised features.
    info
        What it was fitted on and its figures (written into the file as is).
    """

    features: list[str]
    mean: list[float]
    scale: list[float]
    coef: list[float]
    intercept: float
    info: dict = field(default_factory=dict)

    # -- fitting -------------------------------------------------------------------

    @classmethod
    def fit(cls, rows: Sequence[Mapping], *, features: Sequence[str] | None = None,
            l2: float = 1.0, info: Mapping | None = None) -> Calibrator:
        """Fit on ``rows``: each a mapping with ``features`` (name -> value) and ``hit``
        (whether the top answer was within 25 m).

        Parameters
        ----------
        rows
            The training rows (the ``tune`` half).
        features
            Which features to use (``log1p(name)`` allowed); default every feature all
        rows have.
        l2
            Ridge penalty on the standardised coefficients (not the intercept): with
            a hundred rows it keeps a feature that separates by chance from
            driving probabilities to 0 or 1.
        info
            Recorded in the file (set, split, figures).

        Raises
        ------
        GotprError
            No rows, only one outcome, or a feature missing from a row.
        """
        rows = list(rows)
        if not rows:
            raise GotprError("cannot fit a confidence calibrator on no rows")
        names = list(features) if features is not None else sorted(
            set.intersection(*(set(r["features"]) for r in rows)))
        if not names:
            raise GotprError("cannot fit a confidence calibrator: the rows share no feature")
        x = matrix(rows, names)
        y = hits(rows)
        if y.min() == y.max():
            raise GotprError(f"cannot fit a confidence calibrator: all {len(y)} rows are "
                             f"{'hits' if y[0] else 'misses'}")
        mean, scale = standardiser(x)
        w, b = logistic(((x - mean) / scale), y, l2=l2)
        return cls(features=names, mean=mean.tolist(), scale=scale.tolist(), coef=w.tolist(),
                   intercept=float(b), info={"n_rows": len(rows),
                                             "positives": int(y.sum()), "l2": l2,
                                             **dict(info or {})})

    # -- using it ------------------------------------------------------------------

    @property
    def inputs(self) -> list[str]:
        """The answer's features the calibrator reads (``log1p(x)`` reads ``x``)."""
        return sorted({raw_name(f) for f in self.features})

    def predict(self, features: Mapping[str, float]) -> float:
        """P(top answer within 25 m) for one answer's features.

        Raises
        ------
        GotprError
            A feature the calibrator needs is missing (names it).
        """
        return float(self.predict_many([features])[0])

    def predict_many(self, rows: Sequence[Mapping[str, float]]) -> np.ndarray:
        """:meth:`predict` for many feature mappings at once."""
        x = matrix([{"features": r} for r in rows], self.features)
        z = (x - np.asarray(self.mean)) / np.asarray(self.scale) @ np.asarray(self.coef)
        return sigmoid(z + self.intercept)

    # -- file ----------------------------------------------------------------------

    def to_json(self) -> dict:
        return {"format": _FORMAT, "target": TARGET, "model": "logistic",
                "features": self.features, "mean": self.mean, "scale": self.scale,
                "coef": self.coef, "intercept": self.intercept, "info": self.info}

    def save(self, path: Path | str | None = None) -> Path:
        """Write the JSON file (write aside, then rename); default :func:`default_path`."""
        path = Path(path) if path is not None else default_path()
        with atomic_file(path) as tmp:
            tmp.write_text(json.dumps(self.to_json(), indent=2) + "\n", encoding="utf-8")
        return path

    @classmethod
    def load(cls, path: Path | str | None = None) -> Calibrator:
        """Read a calibrator file; default the committed one (:func:`default_path`).

        Raises
        ------
        GotprError
            Missing file, not JSON, or not a calibrator (names the file and the problem).
        """
        path = Path(path) if path is not None else default_path()
        if not path.is_file():
            raise GotprError(f"no confidence calibrator at {path}")
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise GotprError(f"{path}: not a JSON file ({exc})") from exc
        if not isinstance(data, dict) or data.get("format") != _FORMAT:
            raise GotprError(f"{path}: not a confidence calibrator (format is not {_FORMAT})")
        try:
            cal = cls(features=[str(f) for f in data["features"]],
                      mean=[float(v) for v in data["mean"]],
                      scale=[float(v) for v in data["scale"]],
                      coef=[float(v) for v in data["coef"]],
                      intercept=float(data["intercept"]), info=dict(data.get("info", {})))
        except (KeyError, TypeError, ValueError) as exc:
            raise GotprError(f"{path}: broken confidence calibrator ({exc!r})") from exc
        sizes = {len(cal.features), len(cal.mean), len(cal.scale), len(cal.coef)}
        if len(sizes) != 1 or not all(math.isfinite(v) for v in
                                      [*cal.mean, *cal.scale, *cal.coef, cal.intercept]):
            raise GotprError(f"{path}: broken confidence calibrator (lengths or values)")
        return cal


