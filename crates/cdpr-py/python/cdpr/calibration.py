"""Geometry calibration: anchors, drum scales and length offsets from encoder samples (issue 10).

    fitted, report = cdpr.calibration.fit(robot, steps, tensions, known)

Each sample is one resting pose of the platform: the servos' step readings, the tensions the cables
carry there, and, for a printed-sheet target, the pose it was placed at. The model, its priors, the
outlier rule and the report are the core's (``cdpr_core::calibration``): a
weighted Levenberg-Marquardt fit over every anchor's (x, y), every drum scale ``s_i``, every length
offset ``o_i`` and every sample's pose. SI units: m, N, rad.
"""

from __future__ import annotations

from typing import Any, Dict, Literal, Sequence, Tuple

from . import _core
from ._core import Robot

__all__ = ["DEFAULTS", "fit"]

DEFAULTS: Dict[str, Any] = dict(_core.CALIBRATION_DEFAULTS)
"""The core's default settings (``FitOptions::new``), by keyword of :func:`fit`."""


def fit(
    robot: Robot,
    steps: Any,
    tensions: Any,
    known: Any = None,
    *,
    frame: Literal["known-points", "home"] = "known-points",
    home: Any = None,
    length_sigma: float = DEFAULTS["length_sigma"],
    anchor_sigma: float = DEFAULTS["anchor_sigma"],
    drum_sigma: float = DEFAULTS["drum_sigma"],
    offset_sigma: float = DEFAULTS["offset_sigma"],
    placement_sigma: float = DEFAULTS["placement_sigma"],
    rotation_sigma: float = DEFAULTS["rotation_sigma"],
    outlier_sigmas: float = DEFAULTS["outlier_sigmas"],
    holdout: Sequence[int] = (),
    max_iterations: int = DEFAULTS["max_iterations"],
) -> Tuple[Robot, Dict[str, Any]]:
    """Calibrates ``robot``'s anchors, drum scales and length offsets from samples.

    Arguments (one row per sample, e.g. the averages of a CLI log's holds):

    - ``steps``: (n, m) multi-turn servo readings, whole steps (any integer dtype, or floats that are
      whole numbers);
    - ``tensions``: (n, m) tension estimates, N (they stretch the rest lengths);
    - ``known``: (n, 3) poses (x, y, phi; m, rad) the platform was placed at, a row of NaN for a
      free sample; None: every sample is free.

    Keywords:

    - ``frame``: how the world frame is fixed. ``"known-points"``: by the known points' priors (at
      least three must take part); ``"home"``: the first sample's pose is held at ``home`` exactly
      (default the robot's centre pose, where the CLI homes; sample 0's known row is ignored).
    - ``length_sigma`` (m), ``anchor_sigma`` (m), ``drum_sigma`` (relative), ``offset_sigma`` (m),
      ``placement_sigma`` (m), ``rotation_sigma`` (rad): standard deviations of a cable length
      residual and of the priors on the anchors (about the robot's), the drum scales and offsets
      (about 0), and the known points' placement and orientation.
    - ``outlier_sigmas``: a sample with a weighted residual above this after a first, robust fit is
      dropped and the fit repeated.
    - ``holdout``: indices of known points left out of the fit; their prediction error is reported.
    - ``max_iterations``: Levenberg-Marquardt iteration cap per fit.

    Returns ``(fitted, report)``: the calibrated :class:`cdpr.Robot` (fitted anchors, each drum
    diameter scaled so that the length per step grows by ``1 + drum_scale``, each reference length
    shifted by ``offset``) and a dict:

    - ``residual_rms`` (m), ``drum_scale``, ``drum_scale_std``, ``offset`` (m), ``offset_std`` (m):
      arrays (m,); ``anchor_std``: (m, 2) m;
    - ``condition`` (float): condition number of the weighted normal matrix;
    - ``outliers`` (list of int): samples rejected, ascending; ``outlier_threshold_m`` (float);
    - ``holdout_error_m`` (float or None without hold-out points): the largest hold-out position
      error; ``holdout_errors_m`` (list of float, in ``holdout`` order; inf where FK fails);
    - ``reduced_chi_square`` (float), ``iterations`` (int), ``converged`` (bool), ``samples_used``
      (int) of the final fit.

    The standard deviations are not scaled by ``reduced_chi_square``; multiply them by its square
    root for the posterior estimate.

    Raises :class:`cdpr.InputError` for samples or settings the fit cannot use (wrong shapes, NaN,
    steps beyond a winch, too few samples or known points, a bad hold-out index, a sample FK finds
    no pose for), naming the sample index; :class:`cdpr.SingularError` when the samples and priors
    leave a parameter undetermined; :class:`cdpr.ModelError` when the fitted geometry makes no valid
    robot. The GIL is released during the fit.
    """
    return _core.calibration_fit(
        robot,
        steps,
        tensions,
        known,
        frame=frame,
        home=home,
        length_sigma=length_sigma,
        anchor_sigma=anchor_sigma,
        drum_sigma=drum_sigma,
        offset_sigma=offset_sigma,
        placement_sigma=placement_sigma,
        rotation_sigma=rotation_sigma,
        outlier_sigmas=outlier_sigmas,
        holdout=holdout,
        max_iterations=max_iterations,
    )
