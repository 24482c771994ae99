"""Input checks and cleaning before spaCy: markup, entities, control characters; the
not-English heuristic.
"""

from __future__ import annotations

import html
import re
import unicodedata
from functools import lru_cache

from gotpr import settings
from gotpr.errors import TextInputError
from gotpr.text.parse.words import FOREIGN_FUNCTION_WORDS

_TAG_RE = re.compile(r"<[^>]*>")


_SCRIPT_RE = re.compile(r"<(script|style)\b[^>]*>.*?</\1\s*>", re.IGNORECASE | re.DOTALL)


SPACE_RE = re.compile(r"\s+")


def clean_text(text: str) -> str:
    """Strip markup and entities and collapse whitespace.

    ``<script>``/``<style>`` blocks are removed with their content; other
    tags are replaced by a space so that "<p>a</p><p>b</p>" keeps its
    words apart.
    """
    text = _SCRIPT_RE.sub(" ", text)
    text = _TAG_RE.sub(" ", text)
    text = html.unescape(text)
    # Control characters confuse the tokenizer and never carry meaning here; nor do
    # emoji and other pictographs, which spaCy reads as nouns ("cafe 🙂" an object's
    # label, "🙂🙂" an object), or the replacement character of undecodable bytes.
    text = "".join(" " if _dropped(ch) else ch for ch in text)
    return SPACE_RE.sub(" ", text).strip()


#: Symbols kept though their category is "other symbol": they carry a measure.
_KEPT_SYMBOLS = frozenset("°")


@lru_cache(maxsize=4096)
def _dropped(ch: str) -> bool:
    category = unicodedata.category(ch)
    return (category[0] == "C" or (category == "So" and ch not in _KEPT_SYMBOLS)
            or "\U0001F3FB" <= ch <= "\U0001F3FF"  # emoji skin tones (modifier symbols)
            or "\uFE00" <= ch <= "\uFE0F")  # variation selectors (emoji presentation)


def check_text(text) -> None:
    if not isinstance(text, str):
        raise TextInputError(f"description must be a string, got {type(text).__name__}")
    if not text.strip():
        raise TextInputError("empty description")
    if len(text) > settings.MAX_TEXT_CHARS:
        raise TextInputError(
            f"description is {len(text)} characters, over the limit of "
            f"{settings.MAX_TEXT_CHARS} (settings.MAX_TEXT_CHARS)"
        )


def looks_foreign(doc) -> bool:
    """Heuristic: is this text in another language than English?"""
    letters = [ch for ch in doc.text if ch.isalpha()]
    if letters:
        non_latin = sum(1 for ch in letters if not _is_latin(ch))
        if non_latin / len(letters) > 0.5:
            return True
    words = [t.lower_ for t in doc if t.is_alpha]
    if len(words) < 4:
        return False
    english = sum(1 for t in doc if t.is_alpha and t.is_stop)
    foreign = sum(1 for w in words if w in FOREIGN_FUNCTION_WORDS)
    # A name list ("Westpac, Tim Hortons, Karl-Wilhelm-Straße") has few
    # English stop words too, so foreign function words must outnumber them.
    return foreign >= 2 and foreign > english


@lru_cache(maxsize=4096)
def _is_latin(ch: str) -> bool:
    try:
        return "LATIN" in unicodedata.name(ch)
    except ValueError:
        return False
