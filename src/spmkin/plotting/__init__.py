"""Figures of spmkin's mathematics: the mechanism drawing and the shared style. matplotlib is an
optional package (the extra ``plot``); the modules here import it at their top, so using them
needs it (``import spmkin`` loads none of them). The other figures import
it where they are drawn: the studies' (:mod:`spmkin.studies.figures`, which live with the
studies, so plotting depends on the mathematics and never on the studies), the sweep report,
the calibration report and ``spmkin workspace --plot``.

Angles are shown in degrees, always labelled. Every function returns a
:class:`matplotlib.figure.Figure` built without pyplot, so nothing needs a display.
"""
