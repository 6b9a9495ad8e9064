"""Figures of spmkin's mathematics (matplotlib, imported only here): the mechanism drawing and
the shared style. The figures of the studies live with the studies (:mod:`spmkin.studies.figures`),
so plotting depends on the mathematics and never on the studies.

Angles are shown in degrees, always labelled. Every function returns a
:class:`matplotlib.figure.Figure` built without pyplot, so nothing needs a display.
"""
