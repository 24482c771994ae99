"""Things only said to be there: "I'm in front of a bank, there's an ATM", "2 mins walk
from the station, there's a park", "there's a kiosk".

Private to :mod:`gotpr.text.parse.api`, run after linking. "There's X" with no place
phrase of its own says that X is where the speaker is: a description for a robot is said
from the speaker's spot. Each object of such a phrase (and of the list it opens) that got
no edge and no distance from anything is placed ``near`` the speaker.
"""

from __future__ import annotations

from gotpr.scene.geometry import NEAR
from gotpr.text.parse.builder import Builder
from gotpr.text.parse.units import Unit

#: The verb of "there's", as the tokenizer leaves it ("there's", "theres", "there are").
_BE = {"is", "'s", "s", "are", "'re", "re"}
#: Words that may stand between the verb and the object ("there's also a big ...").
_BEFORE = {"a", "an", "the", "some", "also", "another", "two", "three", "few", "several"}
#: Tokens that join the list's further objects ("there's a bench, a bin and a tree").
_GLUE = {",", "and", "&", "a", "an", "the", "some", "also", "two"}


def place_there(low: list[str], units: list[Unit], b: Builder) -> None:
    """Place each edgeless object said only to be there near the speaker."""
    objs = [u for u in units if u.kind == "obj" and u.node is not None]
    placed = {n for src, dst, _ in b.edges for n in (src, dst)}
    listing = False
    last_end = -1
    for u in objs:
        if listing and all(w in _GLUE for w in low[last_end:u.start]) \
                and ("and" in low[last_end:u.start] or "," in low[last_end:u.start]):
            pass  # one more of the list after "there's"
        elif _existential(low, u.start):
            listing = True
        else:
            listing = False
            continue
        last_end = u.end
        if u.node == b.observer or u.node in placed or u.node in b.dist:
            continue
        b.edge(b.obs(), u.node, NEAR)
        placed.add(u.node)


def _existential(low: list[str], start: int) -> bool:
    """Whether "there" and a verb of being, then only articles, stand before ``start``."""
    k = start - 1
    while k >= 0 and low[k] in _BEFORE:
        k -= 1
    return k >= 1 and low[k] in _BE and low[k - 1] == "there"
