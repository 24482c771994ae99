"""Names spaCy's tokenizer would cut apart as contractions ("Im Besch" as "I'm Besch").

Private to :mod:`gotpr.text.parse.api`. The English tokenizer splits "Im", "Hes", "Wed",
"Theres" as contractions typed without an apostrophe ("I" + "m"). Inside a name of the
city (:attr:`~gotpr.text.parse.normalise.Normalised.whole`), or capitalised between a
word that places something and another capitalised word ("on Im Besch", "called Im
Besch"), such a word is a name's word: :func:`kept_whole` tokenizes the text with the
pieces joined again, and :func:`merged_are_proper` tags the joined word a proper noun
after the pipeline has run. Elsewhere ("Im at the station") the split stands.
"""

from __future__ import annotations

#: Words before a capitalised word that make it a name, not "I'm": "on I'm" is no English.
_BEFORE_NAME = {"on", "in", "at", "along", "off", "onto", "into", "the", "of", "from", "to",
                "near", "by", "called", "named", "past", "towards", "toward", "opposite",
                "outside", "behind", "beside", "between", "and", "corner"}
#: The ``Doc.user_data`` key of the character offsets of the words joined again.
_MERGED = "gotpr_merged"


def kept_whole(nlp, norm):
    """``norm``'s text, or its Doc with the pieces of a name's words joined again when
    the tokenizer cut one apart (the pipeline then runs on that Doc)."""
    doc = nlp.make_doc(norm.text)
    runs = _cut_words(doc, norm.whole)
    if not runs:
        return doc
    starts = {doc[a].idx for a, _ in runs}
    with doc.retokenize() as retok:
        for a, b in runs:
            retok.merge(doc[a:b])
    doc.user_data[_MERGED] = starts
    return doc


def _cut_words(doc, spans: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """Token runs ``(start, end)`` of one typed word the tokenizer cut into alphabetic
    pieces, inside a name or capitalised where a name stands."""
    runs = []
    i, n = 0, len(doc)
    while i < n - 1:
        j = i
        while j + 1 < n and not doc[j].whitespace_ and doc[j].is_alpha and doc[j + 1].is_alpha:
            j += 1
        if j > i and _a_name(doc, i, j + 1, spans):
            runs.append((i, j + 1))
        i = j + 1
    return runs


def _a_name(doc, a: int, b: int, spans: list[tuple[int, int]]) -> bool:
    start = doc[a].idx
    if any(x <= start < y for x, y in spans):
        return True
    return (doc[a].text[:1].isupper() and a > 0 and doc[a - 1].lower_ in _BEFORE_NAME
            and b < len(doc) and doc[b].text[:1].isupper() and doc[b].is_alpha)


def merged_are_proper(doc) -> None:
    """Tag the words :func:`kept_whole` joined again as proper nouns."""
    starts = doc.user_data.get(_MERGED)
    if not starts:
        return
    for tok in doc:
        if tok.idx in starts:
            tok.tag_, tok.pos_ = "NNP", "PROPN"
