"""cdpr.calibration.fit on synthetic samples from a "true" robot that differs from the seed model.

The true robot: every anchor of the seed moved 2 mm (in a different direction each), every drum off
by 0.2 % in length per step (alternating sign). Samples: 9 known points on a 3 x 3 grid over 640 mm,
plus 50 free poses in the +-4 N wrench-feasible workspace; their rest lengths (the true robot's
inverse kinematics, unstretched by the closed-form tensions) go through the true winch to whole
servo steps, which is what encoders report. The fit starts from the nominal seed model and is
judged, like the core's tests, by the poses it predicts, not by the anchors it recovers.
"""

import re

import numpy as np
import pytest

import cdpr
from cdpr import calibration

ANCHOR_ERROR_MM = 2.0
ANCHOR_DIRECTIONS_DEG = [30.0, 150.0, 250.0, 330.0]
DRUM_ERRORS = [0.002, -0.002, 0.002, -0.002]  # relative length per step
OUTLIER = (20, 1, 400)  # sample, cable, steps: a 10 mm slip on cable 2 of free sample 11


def true_robot(nominal):
    """The seed with moved anchors and mis-sized drums, built by editing its TOML description."""
    text = nominal.to_toml()
    a = np.radians(ANCHOR_DIRECTIONS_DEG)
    anchors = nominal.anchors[:, :2] * 1e3 + ANCHOR_ERROR_MM * np.c_[np.cos(a), np.sin(a)]
    winch = nominal.winches[0]
    # length per step ~ (drum + cable) / 2 (the helix's lead is a 3e-4 relative correction): scale
    # drum + cable by 1 + e.
    turn_mm = (winch["drum_diameter"] + winch["cable_diameter"]) * 1e3
    head, *cables = text.split("[[cable]]")
    out = [head]
    for i, c in enumerate(cables):
        x, y = (float(v) for v in anchors[i])
        c = re.sub(r"anchor_mm = \[[^\]]*\]", f"anchor_mm = [{x!r}, {y!r}]", c)
        drum = turn_mm * (1 + DRUM_ERRORS[i]) - winch["cable_diameter"] * 1e3
        out.append(c.rstrip("\n") + f"\nwinch = {{ drum_diameter_mm = {drum!r} }}\n\n")
    return cdpr.Robot.from_toml("[[cable]]".join(out))


def observe(robot, poses):
    """What the encoders and the tension estimate report with the platform resting at `poses`."""
    t = robot.tensions(poses)
    assert t.feasible.all()
    rest = robot.inverse_kinematics(poses) / (1 + t.tensions / robot.axial_stiffness)
    return robot.length_to_steps(rest), t.tensions


def locate(robot, steps, tensions):
    """Where `robot` (a model) puts the platform for these readings: forward kinematics of the
    stretched rest lengths (what cdpr_core::fk::pose_from_encoders does)."""
    lengths = robot.steps_to_length(steps) * (1 + tensions / robot.axial_stiffness)
    fk = robot.forward_kinematics(lengths)
    assert fk.converged.all()
    return fk.poses


class Data:
    def __init__(self):
        self.nominal = cdpr.Robot.seed()
        self.true = true_robot(self.nominal)
        rng = np.random.default_rng(1)
        # The grid is centred on the seed circle's centre: about the anchors' centre (-135, 90) mm a
        # 640 mm grid's corner comes within 110 mm of anchor 3, below the 250 mm length_min and beyond
        # the servo's multi-turn range. About the circle's centre every target is +-2 N feasible.
        c = np.asarray(cdpr.SEED_CIRCLE_CENTRE)
        g = np.linspace(-0.32, 0.32, 3)
        self.grid = np.array([[c[0] + x, c[1] + y, 0.0] for y in g for x in g])
        lo, hi = self.nominal.frame_min, self.nominal.frame_max
        box = cdpr.WrenchBox.symmetric(4.0)
        free = []
        while len(free) < 50:
            p = np.array([rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1]), 0.0])
            try:
                lengths = self.true.inverse_kinematics(p)
            except cdpr.InputError:  # outside the frame's cables' reach
                continue
            # +-4 N feasible (as the CLI's free poses), inside length_min and the multi-turn range.
            if self.true.wrench_feasible(p, box).feasible and (lengths > 0.26).all() and (
                np.abs(lengths - 1.05) < 0.75
            ).all():
                free.append(p)
        self.poses = np.vstack([self.grid, free])
        self.steps, self.tensions = observe(self.true, self.poses)
        self.known = np.full((len(self.poses), 3), np.nan)
        # Targets placed with 0.2 mm (1 sigma) pen error; the fit assumes the default 0.5 mm.
        self.known[:9] = self.grid
        self.known[:9, :2] += rng.normal(0.0, 2e-4, (9, 2))
        self.bad_steps = self.steps.copy()
        k, i, slip = OUTLIER
        self.bad_steps[k, i] += slip
        # Evaluation: the seed circle, 72 poses, observed on the true robot.
        self.circle = cdpr.seed_circle(np.radians(np.arange(0.0, 360.0, 5.0)))
        self.circle_steps, self.circle_tensions = observe(self.true, self.circle)

    def circle_error(self, robot):
        """Largest position error (m) of `robot`'s pose estimates over the seed circle."""
        est = locate(robot, self.circle_steps, self.circle_tensions)
        return float(np.linalg.norm(est[:, :2] - self.circle[:, :2], axis=1).max())


@pytest.fixture(scope="module")
def data():
    return Data()


@pytest.fixture(scope="module")
def fitted(data):
    """The fit on the samples with the slipped cable."""
    return calibration.fit(data.nominal, data.bad_steps, data.tensions, data.known)


def test_the_fitted_model_predicts_the_circle_to_well_under_a_millimetre(data, fitted):
    robot, report = fitted
    nominal, calibrated = data.circle_error(data.nominal), data.circle_error(robot)
    # The model errors put the nominal estimate about 2.3 mm off somewhere on the circle.
    assert nominal > 1.5e-3
    # 0.8 mm: the target for a calibrated robot (a pen on a printed sheet). Seen: 0.10 mm,
    # set by the known points' 0.2 mm placement error averaged over 9 points and by the 25 um steps.
    assert calibrated < 0.8e-3
    # And at least 3x better than no calibration (seen: 23x), so the bound is not met by chance.
    assert calibrated * 3 < nominal
    assert report["converged"]
    assert isinstance(robot, cdpr.Robot) and robot.name == "seed calibrated"
    # The fitted robot saves as a description (mm in the file: equal to rounding).
    again = cdpr.Robot.from_toml(robot.to_toml())
    assert np.allclose(again.anchors, robot.anchors, rtol=0, atol=1e-12)
    assert np.allclose(again.length_per_step, robot.length_per_step, rtol=1e-12)


def test_the_slipped_cable_is_reported_as_an_outlier_and_dropped(data, fitted):
    _, report = fitted
    assert report["outliers"] == [OUTLIER[0]]
    assert report["samples_used"] == len(data.poses) - 1
    assert report["outlier_threshold_m"] == pytest.approx(4 * 5e-5)
    # Clean data: nothing rejected, every sample used.
    _, clean = calibration.fit(data.nominal, data.steps, data.tensions, data.known)
    assert clean["outliers"] == [] and clean["samples_used"] == len(data.poses)


def test_the_report_types_and_estimates(data, fitted):
    robot, report = fitted
    for key in ("residual_rms", "drum_scale", "drum_scale_std", "offset", "offset_std"):
        assert isinstance(report[key], np.ndarray) and report[key].shape == (4,), key
        assert report[key].dtype == np.float64
    assert report["anchor_std"].shape == (4, 2)
    for key in ("condition", "outlier_threshold_m", "reduced_chi_square"):
        assert isinstance(report[key], float), key
    assert isinstance(report["iterations"], int) and isinstance(report["samples_used"], int)
    assert isinstance(report["converged"], bool) and isinstance(report["outliers"], list)
    assert report["holdout_error_m"] is None and report["holdout_errors_m"] == []
    # The lengths fit to the steps' quantisation (25 um steps: 7 um rms), far inside length_sigma.
    assert (report["residual_rms"] < 2e-5).all()
    # The drum scales are recovered within 2 of their standard deviations (0.07 %), sign and all.
    assert np.all(np.abs(report["drum_scale"] - DRUM_ERRORS) < 2 * report["drum_scale_std"])
    # Anchors move from the nominal ones towards the true ones (each coordinate within 3 sigma).
    err = np.abs(robot.anchors[:, :2] - data.true.anchors[:, :2])
    assert (err < 3 * report["anchor_std"]).all()


def test_hold_out_points_are_predicted(data):
    # The grid's centre and a corner, left out of the fit; with 7 known points the frame is still fixed.
    _, report = calibration.fit(data.nominal, data.steps, data.tensions, data.known, holdout=[4, 8])
    assert report["samples_used"] == len(data.poses) - 2
    assert len(report["holdout_errors_m"]) == 2
    # Their error includes their own 0.2 mm placement noise (seen 0.13 and 0.23 mm).
    assert report["holdout_error_m"] == max(report["holdout_errors_m"]) < 0.8e-3


def test_self_calibration_from_home(data):
    # Frame 'home': the first sample (a grid corner) is held at its true pose; no known points.
    robot, report = calibration.fit(data.nominal, data.steps, data.tensions, None, frame="home", home=data.poses[0])
    assert report["converged"] and report["outliers"] == []
    # Self-calibration determines the geometry less well than a sheet (seen 1.0 mm against the
    # nominal 2.3 mm): it must still improve on the nominal model.
    assert data.circle_error(robot) < data.circle_error(data.nominal)


def test_steps_of_any_integer_dtype_or_whole_floats_give_the_same_fit(data, fitted):
    for steps in (data.bad_steps.astype(np.int64), data.bad_steps.astype(np.float64)):
        robot, report = calibration.fit(data.nominal, steps, data.tensions, data.known)
        assert robot == fitted[0] and report["outliers"] == fitted[1]["outliers"]


def test_the_defaults_are_the_cores(data):
    assert calibration.DEFAULTS["length_sigma"] == 5e-5 and calibration.DEFAULTS["max_iterations"] == 50
    # Passing nothing to the native function (the core's own defaults) gives the same fit.
    a = calibration.fit(data.nominal, data.steps, data.tensions, data.known)
    b = cdpr._core.calibration_fit(data.nominal, data.steps, data.tensions, data.known)
    assert a[0] == b[0]


@pytest.mark.parametrize(
    "change, match",
    [
        (dict(steps=np.zeros((59, 3), np.int32)), r"^steps must have shape \(N, 4\), one row per sample, got \(59, 3\)$"),
        (dict(tensions=np.ones((58, 4))), r"^tensions must have shape \(59, 4\), one row per sample of steps, got \(58, 4\)$"),
        (dict(known=np.zeros((59, 2))), r"^known must have shape \(59, 3\)"),
        (dict(steps="many"), r"^steps must be real numbers"),
    ],
)
def test_wrong_shapes_are_input_errors(data, change, match):
    args = dict(steps=data.steps, tensions=data.tensions, known=data.known) | change
    with pytest.raises(cdpr.InputError, match=match):
        calibration.fit(data.nominal, **args)


def with_value(a, index, value):
    a = np.array(a, dtype=np.float64)
    a[index] = value
    return a


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda d: dict(tensions=with_value(d.tensions, (7, 2), np.nan)), r"sample index 7: tensions contains NaN"),
        (lambda d: dict(tensions=with_value(d.tensions, (7, 0), np.inf)), r"sample index 7: tensions contains NaN"),
        (lambda d: dict(steps=with_value(d.steps, (5, 2), np.nan)), r"^sample index 5, cable 3: steps\[5, 2\] = NaN is not a whole"),
        (lambda d: dict(steps=with_value(d.steps, (5, 0), 10.5)), r"^sample index 5, cable 1: steps\[5, 0\] = 10.5 is not a whole"),
        (lambda d: dict(steps=with_value(d.steps, (12, 3), 40000)), r"sample index 12, cable 4: 40000 steps .* outside the winch's range"),
        (lambda d: dict(known=with_value(d.known, (3, 1), np.nan)), r"^sample index 3: known\[3\] = .* is partly NaN"),
        (lambda d: dict(known=with_value(d.known, (2, 2), np.inf)), r"sample index 2: known pose contains NaN"),
    ],
)
def test_bad_values_are_input_errors_naming_the_sample(data, change, match):
    args = dict(steps=data.steps, tensions=data.tensions, known=data.known) | change(data)
    with pytest.raises(cdpr.InputError, match=match):
        calibration.fit(data.nominal, **args)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(known=None), r"0 known points take part .* needs at least 3"),
        (dict(frame="sheet"), r"unknown frame 'sheet'; expected 'known-points' or 'home'"),
        (dict(home=[0.0, 0.0, 0.0]), r"home applies to frame='home' only"),
        (dict(frame="home", home=[0.0, 0.0]), r"home must be a pose \(x, y, phi\) of shape \(3,\), got \(2,\)"),
        (dict(frame="home", home=[np.nan, 0.0, 0.0]), r"home pose contains NaN"),
        (dict(holdout=[59]), r"hold-out index 59 does not name one of the 59 samples"),
        (dict(holdout=[30]), r"hold-out sample index 30 has no known pose"),
        (dict(holdout=[-1]), r"hold-out index -1 is negative"),
        (dict(holdout="4"), r"holdout must be a sequence of sample indices, not a str"),
        (dict(length_sigma=0.0), r"option length_sigma = 0 must be a positive finite number"),
        (dict(max_iterations=0), r"max_iterations must be at least 1, got 0"),
        (dict(max_iterations=-3), r"max_iterations must be at least 1, got -3"),
    ],
)
def test_bad_settings_are_input_errors(data, kwargs, match):
    args = dict(known=data.known) | kwargs
    with pytest.raises(cdpr.InputError, match=match):
        calibration.fit(data.nominal, data.steps, data.tensions, **args)


def test_too_few_samples_is_an_input_error(data):
    with pytest.raises(cdpr.InputError, match=r"8 samples take part in the calibration; at least 16 are needed"):
        calibration.fit(data.nominal, data.steps[:8], data.tensions[:8], data.known[:8])


def test_the_submodule_is_reachable_from_the_package():
    assert cdpr.calibration is calibration and "calibration" in cdpr.__all__
    assert calibration.fit.__doc__ and "InputError" in calibration.fit.__doc__
