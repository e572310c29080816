"""Tests of limbsim.render.annotations (no OpenGL): text set in a real font through Pillow, the
scale bar, and muscle names placed only where nothing is drawn."""

from __future__ import annotations

import numpy as np
import pytest

from limbsim.render import annotations as ia
from limbsim import render

WHITE_IMAGE = (120, 400, 3)  # rows, columns


def _white(shape=WHITE_IMAGE) -> np.ndarray:
    return np.full(shape, 255, dtype=np.uint8)


def _ink(image: np.ndarray) -> np.ndarray:
    return (image < ia.BACKGROUND_MIN).any(axis=-1)


def test_text_is_set_in_dejavu_sans_from_matplotlib():
    assert ia.font_path().name == "DejaVuSans.ttf" and ia.font_path().is_file()
    assert ia.font(14).getname()[0] == "DejaVu Sans"


def test_labels_keep_their_case_and_any_character():
    """A bitmap font of capitals drew "abc" as "ABC" and an unknown character as "?"."""
    images = {}
    for text in ("abc", "ABC", "elbow 90°", "elbow 90?"):
        images[text] = _white()
        render.draw_label(images[text], text)
        assert _ink(images[text]).any(), text
    assert not np.array_equal(images["abc"], images["ABC"])
    assert not np.array_equal(images["elbow 90°"], images["elbow 90?"])


def test_text_is_anti_aliased():
    image = _white()
    render.draw_label(image, "Position 4")
    levels = np.unique(image[_ink(image)].min(axis=-1))
    assert len(levels) > 10, "only a few gray levels: a bitmap font, not FreeType's"


def test_the_label_sits_at_the_top_right_and_scales():
    small, large = _white((200, 400, 3)), _white((400, 800, 3))
    box_small = ia.draw_title(small, "position 1", 0.5)
    box_large = ia.draw_title(large, "position 1", 1.0)
    assert box_small[2] <= 400 and box_large[2] <= 800  # inside, at the right edge
    assert box_large[2] >= 800 - 2 * ia.EDGE_PX and box_large[1] <= 2 * ia.EDGE_PX
    h_small, h_large = box_small[3] - box_small[1], box_large[3] - box_large[1]
    assert h_large == pytest.approx(2 * h_small, rel=0.25)


def test_the_scale_bar_is_its_length_at_the_scale():
    image = _white((200, 800, 3))
    length_m, box = ia.draw_scale_bar(image, 1100.0, 1.0, bottom_px=30.0, left_px=24.0)
    assert length_m == 0.1
    dark = image.max(axis=-1) <= 60
    row = 200 - 30
    run = np.flatnonzero(dark[row, :box[2]])
    # the bar: one run from its left end over 0.1 m at 1100 px/m (the text starts after a gap)
    bar = run[run < 24 + 110 + 2]
    assert bar.min() == 24 and bar.max() - bar.min() + 1 == pytest.approx(110, abs=1)
    assert _ink(image[box[1]:box[3] + 1, box[0]:box[2] + 1]).any()
    assert not _ink(image[:box[1] - 1]).any()  # nothing drawn outside its box


def test_names_go_only_where_nothing_is_drawn():
    image = _white((300, 400, 3))
    image[:, 190:210] = 0  # a thick dark band down the middle: the "limb"
    image[140:160, :] = 0  # and across
    before = image.copy()
    path = np.array([[200.0, 20.0], [200.0, 280.0]])
    labels = [ia.Label(name, path, 10.0, name=name) for name in ("first", "second", "third")]
    keep_out = [(0, 0, 80, 80)]
    placed = ia.place_labels(image, labels, 1.0, keep_out=keep_out, inset_px=6)
    assert [p.name for p in placed] == ["first", "second", "third"]
    boxes = [p.box for p in placed]
    for i, (left, top, right, bottom) in enumerate(boxes):
        assert left >= 6 and top >= 6 and right <= 400 - 7 and bottom <= 300 - 7
        assert not _ink(before[top:bottom + 1, left:right + 1]).any(), "a name over the limb"
        assert _ink(image[top:bottom + 1, left:right + 1]).any(), "a box without its text"
        k0, k1, k2, k3 = keep_out[0]
        assert right < k0 or left > k2 or bottom < k1 or top > k3, "a name in a kept-out box"
        for other in boxes[:i]:
            assert right < other[0] or left > other[2] or bottom < other[1] or top > other[3]
    # the leader lines stop short of the path: within the line's half width (clearance) of
    # the point each names, no pixel changed
    rows, cols = np.mgrid[:300, :400]
    for p in placed:
        disc = np.hypot(cols - p.anchor_px[0], rows - p.anchor_px[1]) <= 10.0
        assert np.array_equal(image[disc], before[disc]), p


def test_a_name_without_a_free_place_is_left_out():
    image = np.zeros((60, 60, 3), dtype=np.uint8)  # everything drawn
    placed = ia.place_labels(image, [ia.Label("BIClong", np.array([[30.0, 30.0]]))], 1.0)
    assert placed == []
    assert (image == 0).all()


def test_auto_names_follow_the_values():
    names = ("a", "b", "c", "d")
    colours = render.muscle_colours(names, [0.3, np.nan, 0.9, 0.0], "activation",
                                    value_range=(0.0, 1.0))
    assert render.muscle_label_texts(names, colours, "auto", gray=("b",)) == [
        (2, "c 0.90"), (0, "a 0.30")]  # the largest first; not the NaN, not the zero
    gray = render.muscle_colours(names)
    assert render.muscle_label_texts(names, gray, "auto", gray=("d", "x", "b")) == [
        (3, "d"), (1, "b")]
    assert render.muscle_label_texts(names, gray, ["c"], gray=()) == [(2, "c")]
    assert render.muscle_label_texts(names, gray, None, gray=names) == []
    with pytest.raises(ValueError, match="Unknown muscle 'e'"):
        render.muscle_label_texts(names, gray, ["e"], gray=())
    with pytest.raises(ValueError, match="'auto'"):
        render.muscle_label_texts(names, gray, "all", gray=())
