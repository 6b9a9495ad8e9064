"""The mechanism drawing: labels without colours (used to raise TypeError, zip over None)."""

import spmkin
from spmkin.plotting.mechanism import figure_mechanism


def test_labels_without_colours_draw_a_key():
    d = spmkin.Design.preset("haptic")
    fig = figure_mechanism(d, [d.central_rotation(0.3), d.central_rotation(0.6)],
                           labels=["a", "b"])
    texts = [t.get_text() for legend in fig.legends for t in legend.get_texts()]
    assert {"a", "b"} <= set(texts)
