"""``spmkin design show FILE``: print a design's per-leg geometry and check it.

The checks go beyond the validation of :class:`spmkin.Design` (which already refuses zero
vectors, ``w_K^0`` along ``u_K``, link angles outside (0, pi), parallel platform axes and a
geometry whose legs cannot close anywhere): the fraction of 4096 fixed orientations the design
reaches in its working mode, whether the central position is reachable, its dexterity and
distance to a parallel singularity there, and the number of real assembly modes of the
forward kinematics at the central position.
"""

from __future__ import annotations

import argparse
import math

TYPE_CHECKING = False  # (typing.TYPE_CHECKING, see spmkin/__init__.py)
if TYPE_CHECKING:  # start-up: the library and numpy load when a command runs
    from ..design import Design



def check_report(design: Design) -> list[str]:
    """Lines describing the workspace checks of ``design``.

    Examples
    --------
    >>> from spmkin import Design
    >>> lines = check_report(Design.preset("haptic"))
    >>> lines[1].startswith("central position")
    True
    """
    import numpy as np

    from ..forward import forward_kinematics
    from ..inverse import inverse_kinematics
    from ..jacobians import dexterity, parallel_dexterity
    from ..rotations import sample_rotations

    R = sample_rotations()
    ik = inverse_kinematics(design, R)
    lines = [f"reachable: {100 * float(np.mean(ik.ok)):.1f} % of 4096 uniformly spread "
             f"orientations in working mode {design.working_mode}"]
    phi = np.radians(np.arange(0.0, 360.0, 5.0))
    Rc = design.central_rotation(phi)
    ikc = inverse_kinematics(design, Rc)
    if not np.any(ikc.ok):
        lines.append("central position: not reachable at any self-rotation phi (5 deg steps)")
        return lines
    eta = np.full(len(phi), -1.0)
    eta[ikc.ok] = dexterity(design, Rc[ikc.ok])
    best = int(np.argmax(eta))
    eta_a = float(parallel_dexterity(design, Rc[best]))
    fk = forward_kinematics(design, ikc.theta1[best])
    t1 = ", ".join(f"{math.degrees(t):.4f}" for t in ikc.theta1[best])
    lines.append(f"central position: reachable at {int(np.sum(ikc.ok))} of {len(phi)} "
                 f"self-rotations phi (5 deg steps); the most dexterous, phi = "
                 f"{math.degrees(phi[best]):.0f} deg: theta1 = ({t1}) deg, dexterity "
                 f"{eta[best]:.4f}, parallel dexterity {eta_a:.4f}, {int(fk.n_modes)} real "
                 f"assembly modes")
    return lines


def cmd_design_show(args: argparse.Namespace) -> int:
    """``spmkin design show DESIGN [--no-check]``: print a design's geometry, sensor model and
    limits and, unless ``--no-check``, the workspace checks; returns the exit code.

    Examples
    --------
    >>> import argparse
    >>> code = cmd_design_show(argparse.Namespace(design_file="orbita3d", no_check=True))
    ... # doctest: +ELLIPSIS
    orbita3d: alpha1 = 126.0000 deg, alpha2 = 90.0000 deg, ...
    >>> code
    0
    """
    from ..design import Design

    design = Design.from_spec(args.design_file)
    print(design.summary())
    if not args.no_check:
        for line in check_report(design):
            print(f"  {line}")
    return 0


def add_commands(sub, design_help: str) -> None:
    """Register ``spmkin design show`` on the subparsers ``sub`` of the ``spmkin`` parser.

    Examples
    --------
    >>> import argparse
    >>> parser = argparse.ArgumentParser(prog="spmkin")
    >>> add_commands(parser.add_subparsers(dest="command"), "a preset or a TOML file")
    >>> args = parser.parse_args(["design", "show", "haptic", "--no-check"])
    >>> args.design_file, args.no_check, args.func is cmd_design_show
    ('haptic', True, True)
    """
    p = sub.add_parser("design", help="show and check a design (preset or TOML file)")
    dsub = p.add_subparsers(dest="design_command", required=True)
    s = dsub.add_parser("show", help="print the per-leg geometry, sensor model and limits, and "
                        "check the workspace")
    s.add_argument("design_file", metavar="DESIGN", help=design_help)
    s.add_argument("--no-check", action="store_true",
                   help="only print the geometry (default: also run the workspace checks)")
    s.set_defaults(func=cmd_design_show)
