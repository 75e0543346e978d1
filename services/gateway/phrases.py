"""Goal phrases: their COCO label by synonym ("go to the tv", "television", "navigate to the
sofa", "the plant"), and what else they say: a qualifier ("the nearest chair"), a
reference object ("the chair near the table"), an instance id ("chair #3")."""

import re
from dataclasses import dataclass

SYNONYMS: dict[str, tuple[str, ...]] = {
    "tv": ("tv", "television", "telly", "tv set", "tv monitor", "tvmonitor", "tv screen"),
    "couch": ("couch", "sofa", "settee"),
    "chair": ("chair", "armchair", "stool"),
    "dining table": ("dining table", "table", "kitchen table"),
    "potted plant": ("potted plant", "plant", "houseplant", "pot plant", "flower pot"),
    "refrigerator": ("refrigerator", "fridge"),
    "bed": ("bed",),
    "toilet": ("toilet", "loo", "wc"),
    "sink": ("sink", "basin"),
    "oven": ("oven", "stove"),
    "microwave": ("microwave",),
    "laptop": ("laptop", "notebook computer"),
    "clock": ("clock",),
    "vase": ("vase",),
    "bench": ("bench",),
    "book": ("book", "books"),
    "person": ("person", "human", "someone"),
}

_PHRASE_TO_LABEL = sorted(
    ((phrase, label) for label, phrases in SYNONYMS.items() for phrase in phrases), key=lambda item: -len(item[0])
)


def normalise(text: str) -> str:
    return " ".join(re.sub(r"[^a-z0-9 ]+", " ", text.lower()).split())


def resolve_label(phrase: str) -> str | None:
    """The COCO label a phrase names (the longest synonym it contains), or None."""
    text = f" {normalise(phrase)} "
    for synonym, label in _PHRASE_TO_LABEL:
        if f" {synonym} " in text:
            return label
    return None


QUALIFIERS: dict[str, tuple[str, ...]] = {
    "nearest": ("nearest", "closest"),
    "farthest": ("farthest", "furthest"),
    "largest": ("largest", "biggest"),
    "smallest": ("smallest",),
}
_QUALIFIER_OF = {word: qualifier for qualifier, words in QUALIFIERS.items() for word in words}
_NEAR = re.compile(r"\b(?:next to|close to|near|beside|by)\b")
_INSTANCE = re.compile(r"(?:#\s*|\bnumber\s+|\bno\.?\s+)(\d+)\b")
_LEADING = re.compile(r"^(?:(?:please|can you|could you|go|take me|navigate|drive|fly|head|move|get me|bring me)\s+)*"
                      r"(?:to|towards|over to)?\s*")  # fmt: skip
_ARTICLES = {"the", "a", "an", "my", "some", "one", "that", "this"}


@dataclass(frozen=True)
class GoalPhrase:
    """What a goal query asks for: the object's words, and how to pick among its instances."""

    object_text: str  # "chair", "somewhere to sit"
    qualifier: str | None = None  # nearest | farthest | largest | smallest
    near_text: str | None = None  # "the chair near the table": "table"
    instance_id: int | None = None  # "chair #3"


def _strip(words: str) -> str:
    kept = [w for w in words.split() if w not in _ARTICLES]
    return " ".join(kept)


def parse_phrase(query: str) -> GoalPhrase:
    """ "go to the nearest chair", "take me to the chair near the table", "chair #3", "the biggest
    couch": the object's words, the qualifier, the reference object's words, an instance id."""
    instance = _INSTANCE.search(query.lower())
    text = normalise(_INSTANCE.sub(" ", query.lower()))
    text = _LEADING.sub("", text, count=1)
    near_text = None
    if (near := _NEAR.search(text)) is not None:
        text, near_text = text[: near.start()], _strip(text[near.end() :]) or None
    words = text.split()
    qualifiers = [_QUALIFIER_OF[w] for w in words if w in _QUALIFIER_OF]
    object_text = _strip(" ".join(w for w in words if w not in _QUALIFIER_OF))
    return GoalPhrase(
        object_text=object_text,
        qualifier=qualifiers[0] if qualifiers else None,
        near_text=near_text,
        instance_id=None if instance is None else int(instance.group(1)),
    )
