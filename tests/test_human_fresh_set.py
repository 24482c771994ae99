"""The final-measurement set (bench/data/human_fresh): its README's promises, on the files."""

import json

import pandas as pd
import pytest
from handset_checks import (
    FIELDS,
    capitalised_inside_sentences,
    check_files,
    check_inside_dev_cities,
    check_spots_apart,
    readme_counts,
)

from gotpr import settings
from gotpr.errors import GotprError
from gotpr.evaluate import human

FRESH = settings.REPO_ROOT / "bench" / "data" / "human_fresh"
OTHER_SETS = ("clean", "hurried", "more")
#: How far a spot is from every spot of the other sets, and from the set's other spots.
FROM_OTHER_SETS_M = 150.0
FROM_OWN_M = 75.0


def _others() -> pd.DataFrame:
    return pd.concat([human.load_set(human.set_path(name)) for name in OTHER_SETS])


def test_fresh_set_loads_by_name_with_the_other_sets_fields():
    q = human.load_set(human.set_path("fresh"))
    assert human.set_path("fresh") == FRESH
    assert len(q) == 60 and set(q["region"]) == set(human.DEV_REGIONS)
    assert set(q["split"]) == {"tune", "check"}
    assert set(q["style"]) == set(human.STYLES)
    check_files(FRESH, fields=FIELDS | {"style"}, id_mark="f")
    assert not set(q["id"]) & set(_others()["id"])
    # one region's file alone, as `gotpr evaluate dev_krems --human FILE` reads it
    krems = human.load_set(FRESH / "krems.jsonl")
    assert len(krems) == int((q["region"] == "krems").sum())
    assert krems["split"].tolist() == q.loc[q["region"] == "krems", "split"].tolist()


def test_a_style_outside_the_known_ones_is_refused_naming_the_line(tmp_path):
    row = {"id": "x-1", "lat": 48.41, "lon": 15.61, "text": "by the river", "has_names": False}
    path = tmp_path / "mine.jsonl"
    path.write_text(json.dumps({**row, "style": "careful"}) + "\n"
                    + json.dumps({**row, "id": "x-2", "style": "rushed"}) + "\n")
    with pytest.raises(GotprError, match=r"mine\.jsonl:2: style must be one of careful, "
                                         r"hurried, got 'rushed'"):
        human.load_set(path)


def test_every_spot_is_inside_its_dev_city(tmp_path):
    check_inside_dev_cities(human.load_set(FRESH), tmp_path)


def test_spots_keep_away_from_every_other_sets_spots():
    check_spots_apart(human.load_set(FRESH), _others(), from_others_m=FROM_OTHER_SETS_M,
                      from_own_m=FROM_OWN_M)


def test_name_free_rows_name_nothing_and_about_half_are_name_free():
    q = human.load_set(FRESH)
    for row in q.itertuples():
        if row.style == "hurried":
            # typed in lower case throughout, so a capital is never a name's
            assert row.text == row.text.lower(), row.id
        else:
            names = capitalised_inside_sentences(row.text)
            assert bool(names) == row.has_names, (row.id, names)
    share = (~q["has_names"]).groupby(q["region"]).mean()
    assert share.between(0.4, 0.6).all(), share.to_dict()
    assert 0.45 <= float((~q["has_names"]).mean()) <= 0.55


def test_about_a_quarter_hurried_and_a_few_flawed_name_free_rows():
    q = human.load_set(FRESH)
    hurried = q["style"] == "hurried"
    assert 0.2 <= float(hurried.mean()) <= 0.25
    assert hurried.groupby(q["region"]).sum().min() >= 2
    flawed = q[q["flaw"].notna()]
    assert 4 <= len(flawed) <= 5 and not flawed["has_names"].any()
    assert (flawed["style"] == "careful").all()


def test_readme_counts_are_the_files_counts():
    q = human.load_set(FRESH)
    for region, counts in readme_counts(FRESH, 7).items():
        g = q if region == "all" else q[q["region"] == region]
        assert counts == [len(g), int(g["has_names"].sum()), int((~g["has_names"]).sum()),
                          int((g["style"] == "hurried").sum()),
                          int((g["split"] == "tune").sum()), int((g["split"] == "check").sum()),
                          int(g["flaw"].notna().sum())], region
