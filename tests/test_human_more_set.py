"""The held-out careful set (bench/data/human_more): its README's promises, checked on the files."""

import pandas as pd
from handset_checks import (
    FIELDS,
    capitalised_inside_sentences,
    check_files,
    check_inside_dev_cities,
    check_spots_apart,
    readme_counts,
)

from gotpr import settings
from gotpr.evaluate import human

MORE = settings.REPO_ROOT / "bench" / "data" / "human_more"
#: How far a new spot is from every clean or hurried spot, and from the set's other spots.
FROM_OTHER_SETS_M = 150.0
FROM_OWN_M = 90.0


def _others() -> pd.DataFrame:
    return pd.concat([human.load_set(), human.load_set(human.set_path("hurried"))])


def test_more_set_loads_by_name_with_the_clean_sets_fields():
    q = human.load_set(human.set_path("more"))
    assert human.set_path("more") == MORE
    assert len(q) >= 75 and set(q["region"]) == set(human.DEV_REGIONS)
    assert set(q["split"]) == {"tune", "check"}
    check_files(MORE, fields=FIELDS, id_mark="m")
    assert not set(q["id"]) & set(_others()["id"])


def test_every_spot_is_inside_its_dev_city(tmp_path):
    check_inside_dev_cities(human.load_set(MORE), tmp_path)


def test_spots_are_new_ones():
    check_spots_apart(human.load_set(MORE), _others(), from_others_m=FROM_OTHER_SETS_M,
                      from_own_m=FROM_OWN_M)


def test_name_free_rows_name_nothing_and_about_half_are_name_free():
    q = human.load_set(MORE)
    for row in q.itertuples():
        names = capitalised_inside_sentences(row.text)
        assert bool(names) == row.has_names, (row.id, names)
    share = (~q["has_names"]).groupby(q["region"]).mean()
    assert share.between(0.4, 0.6).all(), share.to_dict()


def test_readme_counts_are_the_files_counts():
    q = human.load_set(MORE)
    for region, counts in readme_counts(MORE, 6).items():
        g = q if region == "all" else q[q["region"] == region]
        assert counts == [len(g), int(g["has_names"].sum()), int((~g["has_names"]).sum()),
                          int((g["split"] == "tune").sum()), int((g["split"] == "check").sum()),
                          int(g["flaw"].notna().sum())], region
