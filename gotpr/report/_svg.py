"""SVG writing for the offline map: escaping, numbers, path data and text placement.

Everything that comes from data is written through :func:`esc`; nothing else writes text.
"""

from __future__ import annotations

import html
import math
import re

import numpy as np
import shapely

# Characters XML 1.0 does not allow (a description may carry them; the browser's XML
# parser would refuse the whole map).
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ufffe\uffff\ud800-\udfff]")


def esc(value: object) -> str:
    """``value`` as text safe inside XML/HTML text and quoted attributes.

    Escapes ``& < > " '`` and drops characters XML 1.0 does not allow.
    """
    return html.escape(_NOT_XML.sub("", str(value)), quote=True)


def num(v: float) -> str:
    s = f"{v:.1f}"
    return "0" if s in ("0.0", "-0.0") else s.removesuffix(".0")


def paths(geoms: np.ndarray) -> list[str]:
    """SVG path data of each geometry (frame coordinates, 0.1 m), vectorised.

    Polygons become closed rings (holes included), lines open subpaths; points and
    empty geometries give an empty string.
    """
    geoms = np.asarray(geoms, dtype=object)
    parts, owner = shapely.get_parts(geoms, return_index=True)
    types = shapely.get_type_id(parts)
    rings, ring_of = shapely.get_rings(parts[types == 3], return_index=True)
    lines = parts[types == 1]
    pieces = np.concatenate([rings, lines])
    piece_owner = np.concatenate([owner[types == 3][ring_of], owner[types == 1]])
    closed = np.arange(len(pieces)) < len(rings)
    coords, index = shapely.get_coordinates(pieces, return_index=True)
    # One C-level conversion of every number; each piece then joins its slice.
    numbers = list(map(str, np.round(coords, 1).ravel().tolist()))
    starts = np.searchsorted(index, np.arange(len(pieces) + 1))
    out = [[] for _ in range(len(geoms))]
    for k in np.argsort(piece_owner, kind="stable"):
        a, b = int(starts[k]), int(starts[k + 1]) - (1 if closed[k] else 0)
        if b - a < 2:
            continue
        out[piece_owner[k]].append(f"M{numbers[2 * a]} {numbers[2 * a + 1]}L"
                                   + " ".join(numbers[2 * a + 2:2 * b])
                                   + ("Z" if closed[k] else ""))
    return ["".join(d) for d in out]


def path_d(geom) -> str:
    """SVG path data of one (multi)line or (multi)polygon in frame coordinates."""
    return paths(np.array([geom], dtype=object))[0]


class Placed:
    """Text already placed, as points along each label's baseline; a new label whose
    points come within a line height of them is skipped."""

    def __init__(self, font: float):
        self.font = font
        self.points = np.empty((0, 2))

    @staticmethod
    def along(x: float, y: float, angle_deg: float, length: float, font: float) -> np.ndarray:
        """Points every half line height along a label centred at ``(x, y)``."""
        n = max(1, math.ceil(length / (font / 2)))
        t = np.linspace(-length / 2, length / 2, n + 1)
        a = math.radians(angle_deg)
        return np.column_stack([x + t * math.cos(a), y + t * math.sin(a)])

    def free(self, points: np.ndarray) -> bool:
        if not len(self.points):
            return True
        d = np.hypot(*(points[:, None, :] - self.points[None, :, :]).transpose(2, 0, 1))
        return bool(d.min() > self.font * 1.1)

    def add(self, points: np.ndarray) -> None:
        self.points = np.vstack([self.points, points])


def text(x: float, y: float, content: str, *, size: float, angle: float = 0.0,
          attrs: str = "") -> str:
    rot = f' transform="rotate({angle:.0f} {num(x)} {num(y)})"' if abs(angle) >= 1 else ""
    return (f'<text x="{num(x)}" y="{num(y)}" font-size="{num(size)}"{rot}{attrs}>'
            f"{esc(content)}</text>")
