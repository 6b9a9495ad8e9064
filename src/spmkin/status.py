"""One status vocabulary for every solver, the tracker and the stream.

Every batch result of spmkin carries a per-sample ``status`` (an int8 array of these codes),
``ok`` (``status == Status.OK``) and ``reason`` (a sentence per failed sample). The compiled
kernels return the plain ints below (numba reads module-level ints as constants); the public
side turns them into :class:`Status` members and reasons with :func:`reason_of`.

Examples
--------
>>> from spmkin.status import Status, reason_of
>>> Status(0).name
'OK'
>>> reason_of(Status.INCONSISTENT)
'inconsistent readings: the fit is rejected by its chi-square test'
"""

from __future__ import annotations

from enum import IntEnum


class Status(IntEnum):
    """Per-sample outcome of a solver (one vocabulary for the whole package).

    Examples
    --------
    >>> Status.OK == 0
    True
    >>> Status.UNCERTAIN.label
    'uncertain'
    """

    OK = 0
    UNREACHABLE = 1  #: the pose cannot be reached in the working mode
    UNOBSERVABLE = 2  #: the sensors do not determine the orientation here
    NOT_CONVERGED = 3  #: an iterative solver did not converge
    NO_START = 4  #: no starting point for an iterative solver
    ILL_POSED = 5  #: a closed form's 2x2 system is (nearly) singular
    DEGENERATE = 6  #: a geometric degeneracy (an axis undefined, v_K along u_K, ...)
    BAD_INPUT = 7  #: a non-finite or otherwise invalid value in this sample
    NEAR_SINGULAR = 8  #: within rounding of a singularity: the answer cannot be trusted
    INCONSISTENT = 9  #: the readings disagree (chi-square test, closure residual)
    UNCERTAIN = 10  #: the propagated 1-sigma uncertainty exceeds the caller's max_sigma
    GLITCH = 11  #: a tracker rejected this sample as a glitch of one sensor
    OUT_OF_LIMITS = 12  #: outside the design's joint limits
    AMBIGUOUS = 13  #: several poses fit and nothing known picks one (a tracker's start-up)
    LOST = 14  #: a tracker lost the pose (a step beyond its reach) and cannot re-acquire it

    @property
    def label(self) -> str:
        """The lower-case, dash-separated name used in files and the stream (``near-singular``).

        Examples
        --------
        >>> Status.NEAR_SINGULAR.label
        'near-singular'
        >>> Status(12).label
        'out-of-limits'
        """
        return self.name.lower().replace("_", "-")


#: The default sentence for each status; solvers may add detail (a leg, a value).
REASONS = {
    Status.OK: "",
    Status.UNREACHABLE: "unreachable: the pose is outside the workspace of the working mode",
    Status.UNOBSERVABLE: "unobservable: these sensors do not determine the orientation here",
    Status.NOT_CONVERGED: "not converged",
    Status.NO_START: "no starting point: no closed form succeeded and no initial was given",
    Status.ILL_POSED: "ill-posed: the closed form's 2x2 system is singular here",
    Status.DEGENERATE: "degenerate geometry: a joint angle is undefined here",
    Status.BAD_INPUT: "bad input: a value is not finite",
    Status.NEAR_SINGULAR: "near-singular: too close to a singularity to tell the modes apart",
    Status.INCONSISTENT: "inconsistent readings: the fit is rejected by its chi-square test",
    Status.UNCERTAIN: "uncertain: the propagated 1-sigma error exceeds max_sigma",
    Status.GLITCH: "glitch: a reading disagrees with the others and the motion",
    Status.OUT_OF_LIMITS: "outside the joint limits of the design",
    Status.AMBIGUOUS: "ambiguous: several assembly modes in the working mode fit the readings "
                      "and no known pose picks one (reset or home the tracker)",
    Status.LOST: "lost: the motion stepped beyond the tracker's reach and several assembly "
                 "modes fit the readings (reset or home the tracker)",
}


def reason_of(code: int) -> str:
    """The default sentence of a status code.

    Examples
    --------
    >>> reason_of(0)
    ''
    """
    return REASONS[Status(int(code))]


# Plain ints for the compiled kernels (numba treats module globals as compile-time constants).
OK = int(Status.OK)
UNREACHABLE = int(Status.UNREACHABLE)
UNOBSERVABLE = int(Status.UNOBSERVABLE)
NOT_CONVERGED = int(Status.NOT_CONVERGED)
NO_START = int(Status.NO_START)
ILL_POSED = int(Status.ILL_POSED)
DEGENERATE = int(Status.DEGENERATE)
BAD_INPUT = int(Status.BAD_INPUT)
NEAR_SINGULAR = int(Status.NEAR_SINGULAR)
INCONSISTENT = int(Status.INCONSISTENT)
UNCERTAIN = int(Status.UNCERTAIN)
GLITCH = int(Status.GLITCH)
OUT_OF_LIMITS = int(Status.OUT_OF_LIMITS)
AMBIGUOUS = int(Status.AMBIGUOUS)
LOST = int(Status.LOST)
