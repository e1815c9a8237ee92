"""CMVision run-length encoding and connected regions."""

import numpy as np
import pytest

from cmdash_team.field import Colour
from cmdash_team.vision.cmvision import encode_runs, find_regions


def _flood_regions(img, colour):
    """Areas of 4-connected components of one colour, by breadth-first search (the slow truth)."""
    seen = np.zeros(img.shape, bool)
    areas = []
    for r0, c0 in zip(*np.nonzero(img == colour), strict=True):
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


def _brute_runs(img, colours):
    runs = []
    for r, row in enumerate(img.tolist()):
        c = 0
        while c < len(row):
            s = c
            while c < len(row) and row[c] == row[s]:
                c += 1
            if row[s] in colours:
                runs.append([r, s, c, row[s]])
    return runs


@pytest.mark.parametrize("colours", [(6,), (6, 200), (70,), (3, 4, 5, 6, 7)])
def test_runs_of_any_class_values(colours):
    # Rows are skipped by a 64-bit mask of the wanted colours: values of 64 and more must neither
    # hide a wanted colour nor be taken for one.
    rng = np.random.default_rng(3)
    img = rng.choice(np.array([1, 6, 70, 134, 200], dtype=np.uint8), size=(30, 20), p=[0.8, 0.05, 0.05, 0.05, 0.05])
    img[5] = 1
    img[7] = 70
    assert encode_runs(img, colours).tolist() == _brute_runs(img, set(colours))


@pytest.mark.parametrize("seed", [0, 1])
def test_span_and_of_select_by_colour_and_area(seed):
    rng = np.random.default_rng(seed)
    img = rng.choice(np.array([Colour.GREEN, Colour.ORANGE, Colour.PINK, Colour.YELLOW], dtype=np.uint8),
                     size=(40, 50), p=[0.4, 0.3, 0.2, 0.1])
    reg = find_regions(img)
    for colour in (Colour.ORANGE, Colour.PINK, Colour.YELLOW, Colour.SKYBLUE, 300):
        for min_area in (1.0, 2.0, 5.5):
            truth = np.flatnonzero((reg.colour == int(colour)) & (reg.area >= min_area))
            lo, hi = reg.span(colour, min_area)
            assert reg.of(colour, min_area).tolist() == truth.tolist() == list(range(lo, hi))
    assert reg.bounds[-1] == len(reg)
