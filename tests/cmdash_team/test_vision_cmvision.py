"""CMVision run-length encoding and connected regions."""

import numpy as np
import pytest

from cmdash_team.field import Colour
from cmdash_team.vision.cmvision import encode_runs, find_regions


def _flood_regions(img, colour):
    """Areas of 4-connected components of one colour, by breadth-first search (the slow truth)."""
    seen = np.zeros(img.shape, bool)
    areas = []
    for r0, c0 in zip(*np.nonzero(img == colour)):
        if seen[r0, c0]:
            continue
        stack, n = [(r0, c0)], 0
        seen[r0, c0] = True
        while stack:
            r, c = stack.pop()
            n += 1
            for rr, cc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
                if 0 <= rr < img.shape[0] and 0 <= cc < img.shape[1] and not seen[rr, cc] and img[rr, cc] == colour:
                    seen[rr, cc] = True
                    stack.append((rr, cc))
        areas.append(n)
    return sorted(areas, reverse=True)


def test_runs_cover_each_row_once():
    img = np.array([[1, 1, 3, 3, 3], [2, 2, 2, 2, 2]], dtype=np.uint8)
    runs = encode_runs(img)
    assert runs.tolist() == [[0, 0, 2, 1], [0, 2, 5, 3], [1, 0, 5, 2]]


def test_regions_bbox_centroid_area_sorted():
    img = np.zeros((10, 12), dtype=np.uint8)
    img[1:3, 1:4] = Colour.ORANGE  # 6 pixels
    img[5:9, 6:8] = Colour.ORANGE  # 8 pixels
    img[8, 8:11] = Colour.ORANGE  # joins the second blob: 11 pixels, L-shaped
    img[0, 11] = Colour.PINK
    reg = find_regions(img)
    orange = reg.of(Colour.ORANGE)
    assert reg.area[orange].tolist() == [11.0, 6.0]
    k = orange[0]
    assert (reg.xmin[k], reg.xmax[k], reg.ymin[k], reg.ymax[k]) == (6, 10, 5, 8)
    ys, xs = np.nonzero(np.pad(img[5:9, 6:11] == Colour.ORANGE, ((5, 1), (6, 1))))
    assert np.isclose(reg.cx[k], xs.mean()) and np.isclose(reg.cy[k], ys.mean())
    assert reg.of(Colour.PINK).size == 1 and reg.of(Colour.YELLOW).size == 0


@pytest.mark.parametrize("seed", [0, 1])
def test_regions_match_flood_fill_on_random_images(seed):
    rng = np.random.default_rng(seed)
    img = rng.choice(np.array([Colour.GREEN, Colour.ORANGE, Colour.PINK], dtype=np.uint8), size=(40, 50),
                     p=[0.5, 0.3, 0.2])
    reg = find_regions(img, colours=(Colour.ORANGE, Colour.PINK))
    for colour in (Colour.ORANGE, Colour.PINK):
        assert reg.area[reg.of(colour)].astype(int).tolist() == _flood_regions(img, colour)
    assert reg.of(Colour.GREEN).size == 0  # not asked for


def test_bad_image_raises():
    with pytest.raises(ValueError):
        find_regions(np.zeros((4, 4), dtype=np.int32))
    with pytest.raises(ValueError):
        encode_runs(np.zeros((4, 4, 3), dtype=np.uint8))
