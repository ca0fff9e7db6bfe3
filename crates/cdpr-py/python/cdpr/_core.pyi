"""Type stubs of the native module cdpr._core (import from ``cdpr`` instead).

Shapes: ``...`` is the batch shape of the poses (``(N,)`` for an (N, dof) input, ``()`` for a single
pose); n = ``robot.dof`` (3 for a planar pose (x, y, phi)), m = ``robot.cable_count``.
Units: m, N, N m, rad, s.
"""

from __future__ import annotations

import os
from typing import Any, Iterator, Literal, Optional, Sequence, Tuple, Union, final

import numpy as np
import numpy.typing as npt

_ArrayLike = npt.ArrayLike
_F64 = npt.NDArray[np.float64]
_Method = Literal["closed_form", "improved_closed_form", "exact", "dykstra", "qp"]
_Choice = Literal["clamped_closed_form", "min_norm", "midpoint"]

__all__ = [
    "CdprError",
    "ModelError",
    "DescriptionError",
    "InputError",
    "SingularError",
    "Robot",
    "WrenchBox",
    "TensionResult",
    "FkResult",
    "Feasibility",
    "WorkspaceMap",
    "StiffnessResult",
    "TrajectorySamples",
    "Path",
    "seed_circle",
    "simulate",
    "Controller",
    "calibration_fit",
    "CALIBRATION_DEFAULTS",
    "STATUS_NAMES",
    "REASON_NAMES",
    "SEED_CIRCLE_RADIUS",
    "SEED_CIRCLE_CENTRE",
    "__version__",
]

STATUS_NAMES: list[str]
REASON_NAMES: list[str]
SEED_CIRCLE_RADIUS: float
SEED_CIRCLE_CENTRE: list[float]
CALIBRATION_DEFAULTS: dict[str, Any]
"""The core's calibration settings (FitOptions::new) by keyword of ``calibration_fit``."""
__version__: str

class CdprError(ValueError):
    """Base class of every error raised by cdpr."""

class ModelError(CdprError):
    """A robot model that cannot be built (a limit out of order, collinear anchors, ...)."""

class DescriptionError(ModelError):
    """A robot description that cannot be read, parsed or built, or describes an unsupported robot type."""

class InputError(CdprError):
    """An argument the algorithms cannot use: wrong shape or dtype, NaN, a pose outside the frame, an unknown option."""

class SingularError(CdprError):
    """A matrix that must be invertible is singular at this pose."""

def seed_circle(s: _ArrayLike) -> _F64:
    """Poses (x, y, 0) on the seed paper's circle (eq. 7) at angles ``s`` (rad): shape s.shape + (3,)."""

@final
class WrenchBox:
    """A required set of wrenches: an axis-aligned box (N on force axes, N m on moment axes)."""

    def __new__(cls, lower: _ArrayLike, upper: _ArrayLike) -> WrenchBox:
        """A box with corners ``lower`` and ``upper``, one value per degree of freedom."""
    @staticmethod
    def symmetric(force: float, moment: float = 0.0) -> WrenchBox:
        """+-``force`` (N) on every force axis and +-``moment`` (N m) on every moment axis."""
    @staticmethod
    def point(wrench: _ArrayLike) -> WrenchBox:
        """A single wrench."""

@final
class TensionResult:
    """Tensions of a batch of poses. Iterating gives ``(tensions, status)``."""

    tensions: _F64
    """Tensions, N, shape (..., m); within the limits in every case (see ``status``)."""
    status: npt.NDArray[np.int8]
    """Status per pose, shape (...): codes of :class:`cdpr.Status` (0 feasible, 1 infeasible, 2 rank
    deficient, 3 not converged, 4 invalid input)."""
    reason: npt.NDArray[np.int8]
    """Why infeasible, codes of :class:`cdpr.Reason`; 0 otherwise."""
    cable: npt.NDArray[np.int8]
    """The cable (0-based) that ``reason`` names (below_min, above_max, empty_interval), else -1."""
    feasible: npt.NDArray[np.bool_]
    """``status == 0``."""
    residual: _F64
    """Equilibrium residual |A f + w| (N and N m mixed, as in A)."""
    margin: _F64
    """Smallest distance to the tension limits, N."""
    iterations: npt.NDArray[np.uint32]
    """Iterations (sweeps, clamps or solver iterations)."""
    method: str
    def __iter__(self) -> Iterator[Any]: ...

@final
class FkResult:
    """Forward kinematics of a batch of length sets. Iterating gives ``(poses, residual, converged)``."""

    poses: _F64
    """Pose estimates, shape (..., n)."""
    residual: _F64
    """Norm of the length residual, m, shape (...)."""
    iterations: npt.NDArray[np.uint32]
    converged: npt.NDArray[np.bool_]
    def __iter__(self) -> Iterator[Any]: ...

@final
class Feasibility:
    """Wrench feasibility of a batch of poses."""

    feasible: npt.NDArray[np.bool_]
    """Every wrench of the required box can be balanced within the limits."""
    margin: _F64
    """Capacity margin, N (moments divided by the characteristic length); >= 0 iff feasible."""
    closure: npt.NDArray[np.bool_]
    """The pose is wrench-closure."""
    tension_factor: _F64
    """min h / max h of the null vector (redundancy one); 0 where not wrench-closure."""

@final
class WorkspaceMap:
    """A planar workspace map; every map has shape (ny, nx) (y then x, as numpy.meshgrid(x, y))."""

    x: _F64
    y: _F64
    phi: float
    feasible: npt.NDArray[np.bool_]
    margin: _F64
    """Capacity margin, N; -inf where the robot cannot be (outside the frame, on an anchor)."""
    closure: npt.NDArray[np.bool_]
    tension_factor: _F64
    feasible_fraction: float

@final
class StiffnessResult:
    """Cartesian stiffness K = K_e + K_g, defined by dW_ext = K dX (N/m, N, N m per rad)."""

    elastic: _F64
    """A diag(EA / L) A^T, shape (..., n, n)."""
    geometric: _F64
    """The tension-dependent geometric part, shape (..., n, n)."""
    total: _F64
    """elastic + geometric."""
    tensions: _F64
    """The tensions used, N, shape (..., m)."""

@final
class Path:
    """A geometric path: a pose as a function of arc length s (m); time it with Robot.sample_trajectory."""

    @staticmethod
    def circle(
        centre: Tuple[float, float],
        radius: float,
        start: float = 0.0,
        direction: int = 1,
        laps: float = 1.0,
        phi: float = 0.0,
        z: float = 0.0,
    ) -> Path:
        """A circle (m) from angle ``start`` (rad), counter-clockwise for direction +1, ``laps`` turns, at orientation phi;
        for spatial robots in the horizontal plane at height ``z`` (m)."""
    @staticmethod
    def seed_circle() -> Path:
        """The seed paper's circle (eq. 7): R = 350 mm about (-125, -110) mm, one lap, phi = 0."""
    @staticmethod
    def line(start: _ArrayLike, end: _ArrayLike, rotation_length: float = 0.0) -> Path:
        """A straight line between two poses; ``rotation_length`` (m/rad) > 0 counts rotation in s."""
    @staticmethod
    def polyline(points: _ArrayLike) -> Path:
        """A polyline through waypoints (K, dof), K >= 2."""

@final
class TrajectorySamples:
    """A sampled trajectory, one row per control period. Iterating gives ``(t, poses)``."""

    t: _F64
    """Sample times, s, shape (K,): 0, T, 2T, ... then the duration exactly."""
    s: _F64
    """Arc length, m, shape (K,)."""
    s_dot: _F64
    """Path speed ds/dt, m/s, shape (K,)."""
    poses: _F64
    """Set-point poses, shape (K, n)."""
    velocities: _F64
    """Pose rates, shape (K, n)."""
    accelerations: _F64
    """Pose accelerations, shape (K, n)."""
    duration: float
    """Total time, s."""
    speed_cap: Optional[float]
    """The path speed (m/s) the cables' speed limits allow, when ``cable_speed_max`` was given."""
    def __iter__(self) -> Iterator[Any]: ...

@final
class Controller:
    """A position, tension or hybrid controller (the seed's Fig. 4) of any supported robot, for
    closing the loop around any plant; call ``step`` once per control period. The bare controller:
    tension filtering and supervision belong to the control cycle that ``simulate`` runs."""

    def __new__(
        cls,
        robot: Robot,
        kind: Literal["position", "tension", "hybrid"] = "hybrid",
        period: float = 1e-3,
        **gains: Union[float, bool],
    ) -> Controller:
        """Gains (SI, per second where they have a time scale): tension_margin, force_gain (1/s),
        pose_gain, project_null_space, max_length_correction, max_length_rate, max_pose_correction,
        pose_time_constant (s), max_pose_rate (m/s). ``period``: the default ``dt`` of ``step``, s."""
    def step(
        self,
        pose_set: _ArrayLike,
        measured_tensions: Optional[_ArrayLike] = None,
        wrench_set: Optional[_ArrayLike] = None,
        dt: Optional[float] = None,
        weight: bool = True,
    ) -> dict[str, Any]:
        """One step of ``dt`` s (default ``period``): lengths (m), steps (int32), pose_command,
        tensions_set, status, reason, saturated (bool per cable), pose_saturated, infeasible. The
        platform's weight joins ``wrench_set`` when the robot file gives gravity (``weight=False``:
        not)."""
    def reset(self) -> None:
        """Forget the force- and position-loop corrections and the homing pretension."""
    @property
    def length_correction(self) -> _F64:
        """Accumulated force-loop length correction per cable, m."""
    @property
    def kind(self) -> str: ...
    @property
    def period(self) -> float: ...
    @property
    def settings(self) -> dict[str, Any]:
        """The gains and limits in force."""

def simulate(
    robot: Robot,
    trajectory: Optional[Path] = None,
    control: Union[None, str, Sequence[str]] = None,
    disturbance: float = 2.0,
    seed: int = 0,
    period: float = 1e-3,
    speed: float = 0.06,
    acceleration: float = 0.2,
    jerk: float = 2.0,
    ideal: bool = False,
    calibrate: Optional[bool] = None,
    **gains: Union[float, bool],
) -> dict[str, Any]:
    """Closed-loop simulation on cdpr-sim's plant through the one control cycle (tension estimates
    from the servo loads, pose from the encoders, supervision, a controlled stop on a safety trigger)
    of any supported robot (its file's platform and gravity on the plant, 15 % heavier than the file
    says) along ``trajectory`` (default the seed circle for the seed's type, else the robot's own
    default circle), with poses (k, dof), tensions (k, m) and errors (k, 2 or 3); ``calibrate`` (the
    load calibration first; default for the seed's type, which alone runs it) for one controller (a dict: time, progress (m
    along the path), plan_index, phase (list of 'follow' / 'stop' / 'hold'), pose_set, pose (true),
    pose_est, error, tensions (true), tensions_est, tensions_set, lengths, slack, over_tension,
    saturated, infeasible, pose_saturated, tracking, outcome ('completed', 'interrupted',
    'safety_stop' or 'unfinished'), stop_reason (str or None), summary) or several ('all' or a list;
    default all three: a dict of such dicts by name). Gains: the controller's, plus tension_filter,
    servo_lag, mass, inertia, slack_tension, grace, over_tension_factor, tracking_limit, stop_decel."""

def calibration_fit(
    robot: Robot,
    steps: _ArrayLike,
    tensions: _ArrayLike,
    known: Optional[_ArrayLike] = None,
    *,
    frame: str = "known-points",
    home: Optional[_ArrayLike] = None,
    length_sigma: Optional[float] = None,
    anchor_sigma: Optional[float] = None,
    drum_sigma: Optional[float] = None,
    offset_sigma: Optional[float] = None,
    placement_sigma: Optional[float] = None,
    rotation_sigma: Optional[float] = None,
    outlier_sigmas: Optional[float] = None,
    holdout: Optional[Sequence[int]] = None,
    max_iterations: Optional[int] = None,
) -> Tuple[Robot, dict[str, Any]]:
    """The native geometry calibration behind ``cdpr.calibration.fit`` (which documents it); None
    for a setting means the core's default (``CALIBRATION_DEFAULTS``)."""

@final
class Robot:
    """A cable robot: immutable geometry, limits and winches, validated once. Today the bindings
    support the seed's type, a planar pose (x, y, phi) with 4 cables."""

    @staticmethod
    def seed() -> Robot:
        """The seed paper's robot with the crossed wiring (closure on the whole circle)."""
    @staticmethod
    def seed_literal() -> Robot:
        """The seed paper's robot with Table 3's wiring as printed (loses closure for s in ~131..316 deg)."""
    @staticmethod
    def from_toml(source: Union[str, os.PathLike[str]]) -> Robot:
        """A robot from a TOML description: a path, or the TOML text (a str with a newline or '=').
        Raises DescriptionError (file, syntax, keys, unsupported pattern or cable count) or ModelError."""
    def to_toml(self) -> str:
        """The TOML description (lengths in mm, as the keys say)."""
    @property
    def name(self) -> Optional[str]: ...
    @property
    def pattern(self) -> str:
        """Motion pattern, e.g. 'planar-pose'."""
    @property
    def dof(self) -> int:
        """Degrees of freedom n."""
    @property
    def cable_count(self) -> int:
        """Number of cables m."""
    @property
    def redundancy(self) -> int:
        """m - n."""
    @property
    def anchors(self) -> _F64:
        """Cable exit points a_i, world frame, m, shape (m, 3)."""
    @property
    def attachments(self) -> _F64:
        """Attachment points b_i, platform frame, m, shape (m, 3)."""
    @property
    def f_min(self) -> _F64:
        """Smallest allowed tension, N, shape (m,)."""
    @property
    def f_max(self) -> _F64:
        """Largest allowed tension, N, shape (m,)."""
    @property
    def length_min(self) -> _F64:
        """Shortest allowed cable length, m, shape (m,)."""
    @property
    def length_max(self) -> _F64:
        """Longest allowed cable length, m, shape (m,)."""
    @property
    def axial_stiffness(self) -> _F64:
        """EA per cable, N (a cable's stiffness is EA / L), shape (m,)."""
    @property
    def length_per_step(self) -> _F64:
        """Cable length per winch step, m, shape (m,)."""
    @property
    def frame_min(self) -> _F64:
        """Lower corner of the anchors' bounding box, m, shape (3,)."""
    @property
    def frame_max(self) -> _F64:
        """Upper corner of the anchors' bounding box, m, shape (3,)."""
    @property
    def characteristic_length(self) -> float:
        """Length, m, that turns moments into forces in margins (the platform's reach)."""
    @property
    def winches(self) -> list[dict[str, Any]]:
        """Each cable's winch: drum_diameter, cable_diameter, pitch (m), steps_per_rev, gear_ratio,
        direction (+1 pays out with increasing steps), zero_offset (steps), reference_length (m)."""
    @property
    def centre_pose(self) -> _F64:
        """Frame centre with zero orientation (the default FK guess), shape (n,)."""
    def inverse_kinematics(self, poses: _ArrayLike) -> _F64:
        """Cable lengths, m: poses (..., n) -> (..., m). Raises InputError for poses outside the frame."""
    def structure_matrix(self, poses: _ArrayLike) -> _F64:
        """A = C^T, column i = [t_i ; (R b_i) x t_i]: poses (..., n) -> (..., n, m). Statics A f + w = 0."""
    def cable_speeds(self, poses: _ArrayLike, pose_rates: _ArrayLike) -> _F64:
        """dL/dt = -A^T x', m/s: poses (..., n) and rates (n,) or (..., n) -> (..., m)."""
    def forward_kinematics(
        self,
        lengths: _ArrayLike,
        guess: Optional[_ArrayLike] = None,
        warm_start: bool = False,
        max_iterations: int = 60,
    ) -> FkResult:
        """Poses from lengths (..., m) by Levenberg-Marquardt; guess (n,) or (..., n), default the
        frame centre; ``warm_start`` chains each set from the previous answer."""
    def tensions(
        self,
        poses: _ArrayLike,
        wrench: Optional[_ArrayLike] = None,
        method: _Method = "closed_form",
        choice: _Choice = "clamped_closed_form",
        reference: Union[None, Literal["mean", "zero"], _ArrayLike] = None,
        tolerance: float = 1e-7,
        max_iterations: int = 2000,
        weight: bool = True,
    ) -> TensionResult:
        """Tensions balancing the external ``wrench`` ((n,) or (..., n), N and N m; default zero), plus the platform's
        weight when the file gives gravity (``weight=False``: without): A f + w = 0 within [f_min, f_max]. Infeasible
        poses are reported in ``status``, not raised."""
    def wrench_feasible(
        self, poses: _ArrayLike, wrench_box: Optional[WrenchBox] = None, weight: bool = True
    ) -> Feasibility:
        """Whether every wrench of ``wrench_box`` (default: zero only), plus the platform's weight when the file gives
        gravity, can be balanced at each pose."""
    def workspace(
        self,
        x: _ArrayLike,
        y: _ArrayLike,
        phi: float = 0.0,
        wrench_box: Optional[WrenchBox] = None,
        weight: bool = True,
    ) -> WorkspaceMap:
        """Wrench-feasibility map over the grid x (nx,) by y (ny,) at orientation phi; maps (ny, nx)."""
    def stiffness(
        self,
        poses: _ArrayLike,
        tensions: Optional[_ArrayLike] = None,
        wrench: Optional[_ArrayLike] = None,
        method: _Method = "closed_form",
        weight: bool = True,
    ) -> StiffnessResult:
        """Cartesian stiffness at poses under ``tensions`` ((m,) or (..., m)), or under the tensions
        ``method`` gives for ``wrench``."""
    def sample_trajectory(
        self,
        path: Path,
        period: float,
        speed: float,
        acceleration: float,
        jerk: Optional[float] = None,
        profile: Literal["s_curve", "trapezoid"] = "s_curve",
        cable_speed_max: Union[None, float, _ArrayLike] = None,
    ) -> TrajectorySamples:
        """Time ``path`` rest to rest under path limits (m/s, m/s^2, m/s^3 on the arc length; the
        jerk is needed by the s_curve only), slowed so that no cable exceeds ``cable_speed_max``
        (m/s) when given, and sample it every ``period`` s."""
    def length_to_steps(self, lengths: _ArrayLike, exact: bool = False) -> npt.NDArray[Any]:
        """Winch steps for lengths (..., m): int32 whole steps (InputError beyond the multi-turn
        range), or float64 unrounded with ``exact``."""
    def steps_to_length(self, steps: _ArrayLike) -> _F64:
        """Cable lengths, m, for winch steps (..., m)."""
    def __eq__(self, other: object, /) -> bool: ...
    def __reduce__(self) -> Tuple[Any, Tuple[str]]: ...
