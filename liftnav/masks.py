"""Detection masks on the bus: the box crop of a boolean mask, so a message stays small."""

import cv2
import numpy as np

from liftnav.messages import ArrayBlob


def integer_box(box_xyxy_px, width_px: int, height_px: int) -> tuple[int, int, int, int]:
    """The pixel rows/columns a float box covers, clipped to the image: x0, y0, x1, y1 (exclusive)."""
    x0, y0, x1, y1 = box_xyxy_px
    x0, y0 = max(int(np.floor(x0)), 0), max(int(np.floor(y0)), 0)
    x1, y1 = min(int(np.ceil(x1)), width_px), min(int(np.ceil(y1)), height_px)
    return x0, y0, max(x1, x0), max(y1, y0)


def crop_mask(mask: np.ndarray, box_xyxy_px) -> ArrayBlob:
    x0, y0, x1, y1 = integer_box(box_xyxy_px, mask.shape[1], mask.shape[0])
    return ArrayBlob.from_array(mask[y0:y1, x0:x1].astype(np.uint8), compress=True)


def full_mask(blob: ArrayBlob | None, box_xyxy_px, width_px: int, height_px: int) -> np.ndarray:
    """(H, W) bool mask of a detection; the whole box when it carries no mask."""
    x0, y0, x1, y1 = integer_box(box_xyxy_px, width_px, height_px)
    mask = np.zeros((height_px, width_px), bool)
    if blob is None:
        mask[y0:y1, x0:x1] = True
        return mask
    crop = blob.to_array()
    if crop.shape != (y1 - y0, x1 - x0):
        raise ValueError(f"mask crop {crop.shape} does not match its box {(y1 - y0, x1 - x0)}")
    mask[y0:y1, x0:x1] = crop.astype(bool)
    return mask


MASK_EDGE_PX = 3  # a person's mask grown by this much: its edge pixels mix the person and what is behind


def dilated(mask: np.ndarray, pixels: int = MASK_EDGE_PX) -> np.ndarray:
    """A boolean mask grown by `pixels` each way (a square kernel)."""
    kernel = np.ones((2 * pixels + 1,) * 2, np.uint8)
    return cv2.dilate(mask.astype(np.uint8), kernel).astype(bool)
