"""One wrong statement in a real city: a description with one swapped direction is still
placed near its spot, the correct one keeps its precision, and the answer says which
statement was left out (issue 16/18)."""

import pytest

from gotpr.position.refine import RefineParams
from gotpr.scene.geometry import haversine_m

CITY = "krems_dev"
#: On Ringstraße in Krems: the B35 14 m south-east, a Volksbank 15 m west, a car park
#: 50 m north-east (bench/osm_around.py krems 48.4095 15.6020).
SPOT = (48.4095, 15.6020)
CORRECT = ("The main road is about 14 m south-east of me, a bank about 15 m west and a car "
           "park about 50 m north-east.")
#: The bank said east instead of west.
SWAPPED = CORRECT.replace("15 m west", "15 m east")


@pytest.fixture(scope="module")
def locator(krems_dev_built):
    from gotpr.locate.locator import Locator

    return Locator.open(CITY, root=krems_dev_built.root)


def _metres(answer) -> float:
    top = answer.results[0]
    return float(haversine_m(*SPOT, top.lat, top.lon))


def test_a_correct_description_keeps_every_object_and_its_precision(locator):
    answer = locator.locate(CORRECT, top_k=5)
    assert _metres(answer) <= 10.0
    assert answer.features["left_out"] == 0.0
    assert not any(m.left_out for m in answer.results[0].matches)
    assert not any("left out" in n for n in answer.notes)


def test_a_swapped_direction_is_left_out_and_the_spot_still_found(locator):
    answer = locator.locate(SWAPPED, top_k=5)
    assert _metres(answer) <= 25.0
    bank = [m for m in answer.results[0].matches if m.query_label == "bank"]
    assert len(bank) == 1 and bank[0].left_out and "east" in bank[0].failed
    assert [m.query_label for m in answer.results[0].matches if m.left_out] == ["bank"]
    assert any("left out" in n and "bank" in n for n in answer.notes)
    assert answer.features["left_out"] > 0.0
    # less sure than the description that holds together
    assert answer.results[0].confidence < locator.locate(CORRECT, top_k=5).results[0].confidence


def test_without_leaving_out_the_wrong_direction_leads_the_answer_away(locator):
    plain = locator.refine_params
    try:
        locator.refine_params = RefineParams(robust=None)
        answer = locator.locate(SWAPPED, top_k=5)
    finally:
        locator.refine_params = plain
    assert _metres(answer) > 25.0
    assert answer.features["left_out"] == 0.0
