"""Text captions on rendered frames (the demos' GIFs): a font sized to the frame, lines in boxes; the
GIFs' frame durations and writing."""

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


def durations_ms(times, hold_s: float) -> list[int]:
    """GIF frame durations [ms] of frames at the simulated ``times`` [s]: the real rate in GIF's 10 ms
    steps (at least one), the last frame held ``hold_s`` [s]."""
    steps = [max(round(100 * b) - round(100 * a), 1) for a, b in zip(times, times[1:])]
    return [10 * n for n in steps] + [10 * round(100 * hold_s)]


def write_gif(path, frames, durations) -> None:
    """``frames`` ((H, W, 3) uint8 each) as a looping GIF at ``path``, ``durations`` [ms] (one, or one per frame)."""
    images = [Image.fromarray(f) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=durations, loop=0)
