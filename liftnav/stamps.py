"""Matching a stamp to the nearest of a sorted sequence of stamps, within a tolerance (a colour
image to its depth, a pose correction to the frame it names)."""

import numpy as np


def nearest_stamp(stamps_ns, stamp_ns: int, tolerance_ns: int) -> int | None:
    """The index of the stamp nearest stamp_ns in sorted stamps_ns (a sequence or an array), or
    None when there is none within tolerance_ns."""
    if not len(stamps_ns):
        return None
    k = int(np.clip(np.searchsorted(stamps_ns, stamp_ns), 1, len(stamps_ns) - 1)) if len(stamps_ns) > 1 else 0
    best = min((k - 1, k) if len(stamps_ns) > 1 else (0,), key=lambda j: abs(int(stamps_ns[j]) - stamp_ns))
    return best if abs(int(stamps_ns[best]) - stamp_ns) <= tolerance_ns else None
