"""The text box of an animation frame, drawn by Pillow onto the rendered pixels."""

from __future__ import annotations

from pathlib import Path

import numpy as np


class Readout:
    """The frame's text box (time, joint values, tool position), drawn by Pillow onto the
    rendered frame: matplotlib lays out and rasterizes a text anew on every draw, which took
    most of a frame's time; Pillow's FreeType caches the glyphs."""

    def __init__(self, at, size, *, dpi: int, fontsize_pt: float = 8.5):
        import matplotlib
        from PIL import ImageFont

        font = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSansMono.ttf"
        self.font = ImageFont.truetype(str(font), round(fontsize_pt * dpi / 72))
        w, h = size
        self.xy = (round(at[0] * w) + 5, round((1 - at[1]) * h) + 4)
        self.text = ""

    def set_text(self, text: str) -> None:
        self.text = text

    def draw(self, rgb: np.ndarray) -> np.ndarray:
        """``rgb`` with the box drawn on it, (h, w, 3) uint8."""
        from PIL import Image, ImageDraw

        image = Image.fromarray(np.ascontiguousarray(rgb))
        pen = ImageDraw.Draw(image)
        x0, y0, x1, y1 = pen.multiline_textbbox(self.xy, self.text, font=self.font, spacing=2)
        pen.rounded_rectangle((x0 - 4, y0 - 3, x1 + 4, y1 + 3), radius=4, fill="white",
                              outline=(179, 179, 179))
        pen.multiline_text(self.xy, self.text, fill="black", font=self.font, spacing=2)
        return np.asarray(image)
