"""cdpr: cable-driven parallel robots in Python, backed by the cdpr Rust core.

SI units everywhere: m, N, N m, rad. A planar pose is (x, y, phi). Batches follow numpy's
convention: ``poses`` of shape (N, dof) (or any (..., dof)) give results of shape (N, ...).

>>> import cdpr, numpy as np
>>> robot = cdpr.Robot.seed()
>>> poses = cdpr.seed_circle(np.radians([0, 72, 144]))
>>> robot.inverse_kinematics(poses).shape
(3, 4)

Errors are exceptions under :class:`CdprError` (a ``ValueError``): :class:`ModelError`
(:class:`DescriptionError`), :class:`InputError` and :class:`SingularError`.

Submodule :mod:`cdpr.calibration`: the geometry calibration (``cdpr.calibration.fit``).
"""

from __future__ import annotations

from enum import IntEnum

from . import _core
from ._core import (
    REASON_NAMES,
    SEED_CIRCLE_CENTRE,
    SEED_CIRCLE_RADIUS,
    STATUS_NAMES,
    CdprError,
    Controller,
    DescriptionError,
    Feasibility,
    FkResult,
    InputError,
    ModelError,
    Path,
    Robot,
    SingularError,
    StiffnessResult,
    TensionResult,
    TrajectorySamples,
    WorkspaceMap,
    WrenchBox,
    seed_circle,
    simulate,
)

from ._log import Log, read_log
from . import calibration

__version__: str = _core.__version__


class Status(IntEnum):
    """Status codes of :attr:`TensionResult.status` (int8 arrays compare equal to these)."""

    FEASIBLE = 0
    """The tensions are within the limits and balance the wrench."""
    INFEASIBLE = 1
    """No tensions within the limits were found; the tensions are clamped, safe set-points."""
    RANK_DEFICIENT = 2
    """The structure matrix has rank below n (a singular pose)."""
    NOT_CONVERGED = 3
    """An iterative method hit its iteration cap; the tensions are the last iterate."""
    INVALID_INPUT = 4
    """The structure matrix, the wrench or the limits contain NaN or an infinity."""


class Reason(IntEnum):
    """Why a result is infeasible (:attr:`TensionResult.reason`); NONE otherwise."""

    NONE = 0
    BELOW_MIN = 1
    """The method's tensions put cable ``cable`` below its f_min (the most violated cable)."""
    ABOVE_MAX = 2
    """The method's tensions put cable ``cable`` above its f_max."""
    EMPTY_INTERVAL = 3
    """Redundancy one: the cables' bounds leave no common null-space coordinate."""
    NOT_WRENCH_CLOSURE = 4
    """The pose is not wrench-closure and no tensions balance the wrench."""
    TOO_FEW_FREE = 5
    """The improved closed form clamped so many cables that fewer than n remain free."""
    OUTSIDE_WRENCH_SET = 6
    """-w lies outside the available wrench set (an exact certificate)."""
    SOLVER_INFEASIBLE = 7
    """The QP solver reported the problem primal infeasible."""


def status_names(status: object) -> object:
    """The names ('feasible', 'infeasible', ...) of an array of status codes, as a numpy array of str."""
    import numpy as np

    return np.asarray(STATUS_NAMES)[np.asarray(status, dtype=np.intp)]


def reason_names(reason: object) -> object:
    """The names ('none', 'below_min', ...) of an array of reason codes, as a numpy array of str."""
    import numpy as np

    return np.asarray(REASON_NAMES)[np.asarray(reason, dtype=np.intp)]


__all__ = [
    "CdprError",
    "Controller",
    "DescriptionError",
    "Feasibility",
    "FkResult",
    "InputError",
    "Log",
    "ModelError",
    "Path",
    "REASON_NAMES",
    "Reason",
    "Robot",
    "SEED_CIRCLE_CENTRE",
    "SEED_CIRCLE_RADIUS",
    "STATUS_NAMES",
    "SingularError",
    "Status",
    "StiffnessResult",
    "TensionResult",
    "TrajectorySamples",
    "WorkspaceMap",
    "WrenchBox",
    "__version__",
    "calibration",
    "read_log",
    "reason_names",
    "seed_circle",
    "simulate",
    "status_names",
]
