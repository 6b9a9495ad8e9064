"""Figures of spmkin (matplotlib, imported only here): mechanism drawings and study plots.

Angles are shown in degrees, always labelled. Every function returns a
:class:`matplotlib.figure.Figure` built without pyplot, so nothing needs a display.
"""
