"""Goal phrases to COCO labels: "go to the tv", "television", "navigate to the sofa", "the plant"."""

import re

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
