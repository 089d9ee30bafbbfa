"""The vehicles' colours in the figures and the animation, and the colour that means "too close".

Red means too close (a pair below the separation, the exclusion region), so no vehicle is red:
matplotlib's default cycle with its red swapped for an indigo up to ten vehicles, else hues a golden
angle apart that leave out the reds.
"""
from __future__ import annotations

import colorsys

TOO_CLOSE = "#e00000"
CYCLE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#393b79", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")
HUES = (35.0, 325.0)  # degrees: the hues of the generated colours, clear of red on both sides
GOLDEN = 0.381966  # a golden angle, as a fraction of the circle: consecutive vehicles get distant hues
LIGHTNESS, SATURATION = 0.42, 0.7


def vehicle_colours(count: int) -> list[str]:
    """``count`` colours, one per vehicle in order, as ``#rrggbb``; none of them red."""
    if count <= len(CYCLE):
        return list(CYCLE[:count])
    low, high = HUES
    hues = (low + (index * GOLDEN) % 1.0 * (high - low) for index in range(count))
    rgb = (colorsys.hls_to_rgb(hue / 360.0, LIGHTNESS, SATURATION) for hue in hues)
    return ["#" + "".join(f"{round(255 * channel):02x}" for channel in colour) for colour in rgb]
