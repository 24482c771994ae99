"""Everyday words for OSM tag values, used only to write paraphrased descriptions.

This package is private to :mod:`gotpr.text.describe`. Nothing that parses or
matches descriptions may import it: the ``paraphrased`` tier measures whether
the matcher copes with words people use ("car park") for what the map says
("parking"), and a matcher that read this list would pass that test by
cheating. ``tests/test_describe.py`` enforces the isolation.

Lookups go by ``(tag_key, tag_value)`` first, because one value reads
differently under different keys (``highway=residential`` is a street,
``landuse=residential`` is houses), then by value, then by key.

The words are private modules of this package: ``_services``, ``_places`` and
``_outdoors`` (the value words, by topic), ``_typewords`` (the lookup), ``_number``
(agreement) and ``_streets`` (street-name spellings).
"""

from gotpr.text.describe.lexicon._number import grammatical_number
from gotpr.text.describe.lexicon._streets import is_way_name, street_name_variants
from gotpr.text.describe.lexicon._typewords import KEY_VALUE_WORDS, VALUE_WORDS, everyday_words

__all__ = ["KEY_VALUE_WORDS", "VALUE_WORDS", "everyday_words", "grammatical_number",
           "is_way_name", "street_name_variants"]
