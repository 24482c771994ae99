"""The query side on a target patch (the KITTI extract): what a caller reads stays true.

Found by the end-to-end smoke on the target patches; each test is the bug's case on the
real built city.
"""

from __future__ import annotations

import pytest

from gotpr.locate.locator import Locator
from gotpr.retrieval.paths import checkpoint_path

pytestmark = pytest.mark.skipif(not checkpoint_path().exists(),
                                reason="the committed embedder checkpoint is missing")

CITY = "kitti"
#: fits several places of the patch (a bakery with houses beside it is common there)
SEVERAL = "a bakery to my northeast and houses to the north"


@pytest.fixture(scope="module")
def locator(kitti_built):
    loc = Locator.open(CITY, root=kitti_built.root)
    yield loc
    loc.close()


def _several_note(answer) -> str | None:
    notes = [n for n in answer.notes if n.startswith("the description fits several places")]
    assert len(notes) <= 1, answer.notes
    return notes[0] if notes else None


def _note_tells_the_shown_shares(answer) -> None:
    first, second = answer.results[0], answer.results[1]
    note = _several_note(answer)
    if second.prob >= 0.5 * first.prob:
        assert note is not None, answer.notes
        assert f"holds {second.prob:.0%} of the probability against {first.prob:.0%}" in note
    else:
        assert note is None, (note, first.prob, second.prob)


def test_the_several_places_note_tells_the_shares_after_the_answers(locator):
    before = locator.locate(SEVERAL, top_k=3)
    assert before.questions, "the test description should fit several places"
    _note_tells_the_shown_shares(before)
    changed = 0
    for q in before.questions[:2]:
        for said in (True, False):
            after = locator.locate(SEVERAL, top_k=3, answers=[(q.id, said)])
            assert any(n.startswith("re-ranked by your answers") for n in after.notes)
            _note_tells_the_shown_shares(after)
            changed += _several_note(after) != _several_note(before)
    # the answers moved the shares: a note copied from before them would be stale
    assert changed > 0
