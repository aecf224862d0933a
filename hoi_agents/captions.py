"""Text captions on rendered frames (the demos' GIFs): a font sized to the frame, lines in boxes."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw, ImageFont


def font(height: int):
    """PIL's default font at about 1/22 of a ``height``-pixel frame."""
    try:
        return ImageFont.load_default(size=max(10, height // 22))
    except TypeError:  # Pillow without FreeType: the fixed bitmap font
        return ImageFont.load_default()


def caption(image: np.ndarray, lines: list[tuple[str, tuple[int, int, int]]], face) -> np.ndarray:
    """``image`` (H, W, 3) uint8 with ``lines`` (text, RGB colour) written top left, each on black."""
    img = Image.fromarray(image)
    draw = ImageDraw.Draw(img)
    y = 4
    for text, colour in lines:
        box = draw.textbbox((6, y), text, font=face)
        draw.rectangle((box[0] - 3, box[1] - 2, box[2] + 3, box[3] + 2), fill=(0, 0, 0))
        draw.text((6, y), text, fill=colour, font=face)
        y = box[3] + 5
    return np.asarray(img)
