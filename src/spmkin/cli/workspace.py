"""``spmkin workspace``: the boundary of a design's workspace, the largest tilt per azimuth
(:func:`spmkin.workspace.workspace_boundary`), printed as a labelled table (degrees) and, with
``-o``, plotted (PNG or SVG, written atomically)."""

from __future__ import annotations

import argparse
import math
import sys

from ..errors import InputError
from ..status import Status
from .args import add_design_option, add_output_option, float_in

TYPE_CHECKING = False  # (typing.TYPE_CHECKING, see spmkin/__init__.py)
if TYPE_CHECKING:  # start-up: the library and numpy load when a command runs
    import numpy as np

    from ..workspace import WorkspaceBoundary



def _axis(text: str) -> np.ndarray:
    """``x,y,z`` as a 3-vector (the tilt axis in {B}).

    Examples
    --------
    >>> _axis("0,0,1").tolist()
    [0.0, 0.0, 1.0]
    """
    import numpy as np

    parts = text.split(",")
    try:
        v = np.array([float(p) for p in parts])
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected x,y,z (three numbers), got {text!r}"
                                          ) from None
    if v.shape != (3,) or not np.all(np.isfinite(v)) or not np.any(v != 0):
        raise argparse.ArgumentTypeError(f"expected x,y,z (three finite numbers, not all "
                                          f"zero), got {text!r}")
    return v


def boundary_lines(b: WorkspaceBoundary) -> list[str]:
    """The boundary as CSV lines: a header (units in the names), one row per azimuth.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> b = spmkin.workspace_boundary(spmkin.Design.preset("orbita3d"),
    ...                               azimuths=np.radians([0.0]))
    >>> boundary_lines(b)
    ['azimuth_deg,max_tilt_deg,status', '0,69.0948,unreachable']
    """
    lines = ["azimuth_deg,max_tilt_deg,status"]
    for az, tilt, code in zip(b.azimuth, b.tilt, b.status, strict=True):
        t = "" if not math.isfinite(float(tilt)) else f"{math.degrees(float(tilt)):.4f}"
        lines.append(f"{math.degrees(float(az)):g},{t},{Status(int(code)).label}")
    return lines


def boundary_figure(b: WorkspaceBoundary, title: str):
    """A polar plot of the boundary: azimuth round, largest tilt (deg) outward.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> b = spmkin.workspace_boundary(spmkin.Design.preset("orbita3d"),
    ...                               azimuths=np.radians([0.0, 120.0, 240.0]))
    >>> fig = boundary_figure(b, "orbita3d")
    >>> len(fig.axes)
    1
    """
    import numpy as np
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.5, 5.5))
    ax = fig.add_subplot(projection="polar")
    az = np.append(b.azimuth, b.azimuth[:1])
    tilt = np.degrees(np.append(b.tilt, b.tilt[:1]))
    ax.plot(az, tilt, color="#1f78b4", lw=1.8, label="largest tilt")
    ax.fill(az, np.nan_to_num(tilt), color="#1f78b4", alpha=0.15)
    ax.set_title(f"{title}: workspace boundary\nlargest tilt (deg) per azimuth (deg) about "
                 f"axis ({', '.join(f'{v:.3f}' for v in b.axis)}), twist "
                 f"{math.degrees(b.twist):g} deg", fontsize=9)
    ax.set_rlabel_position(22.5)  # type: ignore[attr-defined]  # a polar axes
    ax.legend(loc="lower right", fontsize=8)
    return fig


def cmd_workspace(args: argparse.Namespace) -> int:
    """``spmkin workspace``: print the boundary, and plot it with ``-o``.

    Examples
    --------
    >>> import contextlib, io
    >>> from .main import main as _main
    >>> out = io.StringIO()
    >>> with contextlib.redirect_stdout(out):
    ...     code = _main(["workspace", "--design", "orbita3d", "--azimuth-step-deg", "120"])
    >>> code, out.getvalue().splitlines()[:2]
    (0, ['azimuth_deg,max_tilt_deg,status', '0,54.0000,unreachable'])
    """
    import numpy as np

    from ..atomic import save_figure
    from ..workspace import workspace_boundary

    design = args.design
    step = args.azimuth_step_deg
    azimuths = np.radians(np.arange(0.0, 360.0 - 1e-9, step))
    try:
        b = workspace_boundary(design, axis=args.axis, azimuths=azimuths,
                               twist=math.radians(args.twist_deg),
                               step=math.radians(args.tilt_step_deg))
    except InputError as exc:
        raise InputError(f"spmkin workspace: {exc}") from None
    print("\n".join(boundary_lines(b)))
    if args.output:
        save_figure(boundary_figure(b, design.name), args.output)
    if np.isnan(b.tilt).all():
        print(f"spmkin workspace: {b.reason[0]} (try another --twist-deg)",
              file=sys.stderr)
    return 0


def add_commands(sub, design_help: str) -> None:
    """Register ``spmkin workspace`` on the subparsers ``sub``.

    Examples
    --------
    >>> from .main import build_parser
    >>> build_parser().parse_args(["workspace"]).func is cmd_workspace
    True
    """
    p = sub.add_parser(
        "workspace", help="workspace boundary: the largest tilt per azimuth (deg)",
        epilog="Output: one row per azimuth: azimuth_deg, max_tilt_deg (the largest tilt of "
               "the platform axis away from the reference pose toward that azimuth, deg) and "
               "status (what stops it: unreachable, out-of-limits, degenerate; ok when the "
               "tilt reaches 180 deg). The reference pose is the central pose with the given "
               "self-rotation, turned onto --axis; azimuth 0 is toward e_x projected (e_y if "
               "the axis is near e_x).")
    add_design_option(p, design_help)
    p.add_argument("--axis", type=_axis, default=None, metavar="X,Y,Z",
                   help="the tilt axis in the base frame (default: the design's symmetry "
                        "axis z_c)")
    p.add_argument("--twist-deg", type=float_in(-360.0, 360.0, lo_open=False), default=30.0,
                   metavar="DEG",
                   help="the reference pose's self-rotation (deg) (default: 30; the haptic "
                        "design's central pose is outside at 0)")
    p.add_argument("--azimuth-step-deg", type=float_in(0.1, 180.0, lo_open=False),
                   default=5.0, metavar="DEG", help="azimuth spacing (deg) (default: 5)")
    p.add_argument("--tilt-step-deg", type=float_in(0.01, 10.0, lo_open=False), default=0.5,
                   metavar="DEG",
                   help="the tilt scan's spacing before bisection (deg) (default: 0.5)")
    add_output_option(p, "also plot the boundary to FILE (.png or .svg) (default: none, print "
                      "only)", suffixes=(".png", ".svg"), stdout=False)
    p.set_defaults(func=cmd_workspace)
