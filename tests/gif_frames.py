"""Reading the demos' GIFs back in tests."""

import numpy as np
from PIL import Image


def gif_frames(path) -> tuple[list[np.ndarray], list[int]]:
    """Every frame of the GIF at ``path`` as an (H, W, 3) int array, and each frame's duration [ms]."""
    gif = Image.open(path)
    frames, durations = [], []
    for i in range(gif.n_frames):
        gif.seek(i)
        frames.append(np.asarray(gif.convert("RGB")).astype(int))
        durations.append(gif.info["duration"])
    return frames, durations
