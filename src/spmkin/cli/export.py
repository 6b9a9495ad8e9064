"""``spmkin export mjcf|urdf DESIGN -o FILE`` and ``spmkin study physics``.

``export mjcf`` writes the MuJoCo model of :func:`spmkin.export.to_mjcf`, ``export urdf`` the
URDF of :func:`spmkin.export.to_urdf` (``-o -`` is stdout; files are written atomically).
``study physics`` runs :func:`spmkin.studies.physics.run_physics` (needs ``spmkin[sim]``),
prints its findings and, with ``--out``, writes ``figures/physics.png`` and ``physics.txt``.
Lengths in metres, masses in kilograms, angles in degrees.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from .args import (
    add_design_option,
    add_output_option,
    add_sigma_option,
    design_arg,
    finite_float,
    float_in,
    name_list,
    nonneg_int,
    output_dir,
)

TYPE_CHECKING = False  # (typing.TYPE_CHECKING, see spmkin/__init__.py)
if TYPE_CHECKING:  # start-up: the library and numpy load when a command runs
    from ..design import Design


DEG = math.pi / 180.0
SCENARIOS = ("zero-g", "gravity", "gravity+payload")


def add_commands(sub, design_help: str) -> None:
    """Register ``export mjcf``, ``export urdf`` and, on the ``study`` command registered
    before it, ``study physics``.

    Examples
    --------
    >>> from spmkin.cli import build_parser
    >>> args = build_parser().parse_args(["export", "mjcf", "orbita3d", "--actuator", "motor"])
    >>> args.design.name, args.actuator, args.output
    ('orbita3d', 'motor', '-')
    >>> build_parser().parse_args(["study", "physics", "--duration", "1"]).duration
    1.0
    """
    p = sub.add_parser("export", help="write a design as a MuJoCo (MJCF) or URDF model")
    esub = p.add_subparsers(dest="export_format", required=True, metavar="FORMAT")
    for fmt, suffixes, helptext in (
            ("mjcf", (".xml", ".mjcf"), "MuJoCo model: nine hinges, the loops closed by "
             "equality constraints, actuators, joint sensors named as spmkin's"),
            ("urdf", (".urdf", ".xml"), "URDF: the open tree, the loop closures documented as "
             "pairs of frames")):
        q = esub.add_parser(fmt, help=helptext)
        q.add_argument("design", type=design_arg, metavar="DESIGN", help=design_help)
        add_output_option(q, f"output file ({', '.join(suffixes)}) or - for "
                                            "stdout (default)", suffixes=suffixes, default="-")
        q.add_argument("--platform-mass", type=float_in(0.0, 1e6), default=0.1,
                       help="platform mass (kg, default 0.1)")
        q.add_argument("--link-mass", type=float_in(0.0, 1e6), default=0.05,
                       help="mass of each proximal and distal link (kg, default 0.05)")
        q.add_argument("--payload-mass", type=float_in(0.0, 1e6, lo_open=False), default=0.0,
                       help="payload mass (kg, default 0)")
        q.add_argument("--payload-com", type=finite_float, nargs=3, default=(0.0, 0.0, 0.0),
                       metavar=("X", "Y", "Z"), help="payload centre of mass in {P} (m)")
        if fmt == "mjcf":
            q.add_argument("--actuator", choices=("position", "motor"), default="position",
                           help="position servos (default) or torque motors")
            q.add_argument("--closure", choices=("weld", "connect"), default="weld",
                           help="equality constraints closing legs B and C (default weld)")
            q.add_argument("--kp", type=float_in(0.0, 1e9), default=20.0,
                           help="position servo stiffness (N m/rad, default 20)")
            q.add_argument("--kv", type=float_in(0.0, 1e9, lo_open=False), default=0.5,
                           help="position servo damping (N m s/rad, default 0.5)")
            q.add_argument("--no-gravity", action="store_true",
                           help="zero gravity (default (0, 0, -9.81) m/s^2 in {B})")
        q.set_defaults(func=cmd_export)

    study = sub.choices.get("study")
    if study is None:
        raise RuntimeError("spmkin.cli.export must be registered after spmkin.cli.studies")
    ssub = next(a for a in study._actions if isinstance(a, argparse._SubParsersAction))
    q = ssub.add_parser("physics", help="the singular trajectory (Fig. 6) driven through "
                        "MuJoCo's model: mode changes and every estimator (needs spmkin[sim])")
    add_design_option(q, design_help)
    q.add_argument("--seed", type=nonneg_int, default=0, help="random seed (>= 0)")
    add_sigma_option(q)
    q.add_argument("--duration", type=float_in(0.0, 3600.0), default=2.0,
                   help="seconds for phi 40 -> 60 -> 40 deg (default 2; readings at 1 kHz)")
    q.add_argument("--scenarios", type=name_list(SCENARIOS, "scenario"),
                   default=",".join(SCENARIOS), help="comma separated: " + ", ".join(SCENARIOS))
    q.add_argument("--out", type=output_dir, metavar="DIR",
                   help="folder for figures/physics.png and physics.txt (default: print only)")
    q.set_defaults(func=cmd_study_physics)


def _masses(args):
    from ..export import MassProperties

    return MassProperties(proximal_mass=args.link_mass, distal_mass=args.link_mass,
                          platform_mass=args.platform_mass, payload_mass=args.payload_mass,
                          payload_com=tuple(args.payload_com))


def cmd_export(args: argparse.Namespace) -> int:
    """Write the MJCF or URDF of ``args.design`` to ``args.output`` (atomically).

    Examples
    --------
    >>> import contextlib, io
    >>> from spmkin.cli import main
    >>> out = io.StringIO()
    >>> with contextlib.redirect_stdout(out):
    ...     code = main(["export", "urdf", "haptic"])
    >>> code, out.getvalue().count("<joint ")
    (0, 13)
    """
    from ..atomic import atomic_write_text
    from ..export import to_mjcf, to_urdf

    design: Design = args.design
    if args.export_format == "mjcf":
        text = to_mjcf(design, actuator=args.actuator, closure=args.closure, kp=args.kp,
                       kv=args.kv, masses=_masses(args),
                       gravity=(0.0, 0.0, 0.0) if args.no_gravity else (0.0, 0.0, -9.81))
    else:
        text = to_urdf(design, masses=_masses(args))
    if args.output == "-":
        print(text, end="")
    else:
        atomic_write_text(args.output, text)
    return 0


def cmd_study_physics(args: argparse.Namespace) -> int:
    """Run the physics study and print (and with ``--out`` write) its findings.

    Examples
    --------
    >>> import contextlib, io
    >>> from spmkin.cli import main
    >>> out = io.StringIO()
    >>> with contextlib.redirect_stdout(out):
    ...     code = main(["study", "physics", "--duration", "0.1", "--scenarios", "zero-g"])
    >>> code, out.getvalue().startswith("physics simulation of the singular trajectory")
    (0, True)
    """
    from ..atomic import atomic_write_text, save_figure
    from ..studies.physics import figure_physics, run_physics

    study = run_physics(args.design, seed=args.seed, sigma=args.sigma_deg * DEG,
                        duration=args.duration, scenarios=args.scenarios)
    text = study.summary()
    print(text)
    if args.out:
        out = Path(args.out)
        (out / "figures").mkdir(parents=True, exist_ok=True)
        save_figure(figure_physics(study), out / "figures" / "physics.png")
        atomic_write_text(out / "physics.txt", text + "\n")
        print(f"wrote {out}/")
    return 0
