//! Tension distribution against the reference values (cdpr-math.md section 4) and against each other.

use crate::Real;
use nalgebra::{SMatrix, SVector};
use proptest::prelude::*;

use super::*;
use crate::kinematics::inverse;
use crate::seed;

/// Wrench closure for redundancy one: the null vector (normalised to a positive sum) has positive
/// entries. The workspace module's general facet test is checked against this one in its own tests; the
/// copy here keeps the tension module's tests from depending on the workspace module.
fn wrench_closure(a: &SMatrix<Real, 3, 4>) -> bool {
    // 1e-12 relative to |h| = 1, the workspace module's threshold for the closure boundary.
    null_vector(a).is_some_and(|h| h.iter().all(|&x| x > 1e-12))
}

fn seed_a(s_deg: Real) -> SMatrix<Real, 3, 4> {
    inverse(&seed::robot(), &seed::circle_pose(s_deg.to_radians())).unwrap().structure
}

fn w(fx: Real, fy: Real, mz_nmm: Real) -> SVector<Real, 3> {
    SVector::from([fx, fy, mz_nmm * 1e-3])
}

fn close(actual: &SVector<Real, 4>, expect: [Real; 4], tol: Real) -> bool {
    (0..4).all(|i| (actual[i] - expect[i]).abs() < tol)
}

/// The reference prints tensions to 3 or 4 decimals: compare within 6e-4 N (half a unit of the 3rd
/// decimal plus rounding of the anchors' own 3-digit values).
const REF_TOL: Real = 6e-4;

const LIMITS: Limits<4> = Limits {
    f_min: SVector::from_array_storage(nalgebra::ArrayStorage([[1.0; 4]])),
    f_max: SVector::from_array_storage(nalgebra::ArrayStorage([[20.0; 4]])),
};

#[test]
fn seed_circle_reference_tensions() {
    let table = [
        (0.0, [13.017, 12.121, 5.226, 6.896], [2.491, 2.320, 1.000, 1.320]),
        (72.0, [10.411, 12.788, 10.153, 6.911], [1.507, 1.850, 1.469, 1.000]),
        (144.0, [7.744, 6.427, 12.238, 12.586], [1.205, 1.000, 1.904, 1.958]),
        (216.0, [10.873, 4.025, 8.609, 13.364], [2.702, 1.000, 2.139, 3.321]),
        (288.0, [12.812, 5.645, 3.674, 12.351], [3.488, 1.537, 1.000, 3.362]),
    ];
    let zero = SVector::zeros();
    for (s, cf, min_norm) in table {
        let a = seed_a(s);
        let r = closed_form(&a, &zero, &LIMITS);
        assert!(r.is_feasible() && close(&r.tensions, cf, REF_TOL), "CF at s = {s}: {}", r.tensions);
        let c = exact(&a, &zero, &LIMITS, Choice::ClampedClosedForm).unwrap();
        assert!(close(&c.tensions, cf, REF_TOL), "clamped CF at s = {s}");
        let m = exact(&a, &zero, &LIMITS, Choice::MinNorm).unwrap();
        assert!(m.is_feasible() && close(&m.tensions, min_norm, REF_TOL), "min-norm at s = {s}: {}", m.tensions);
        // Residuals are rounding-level: A has entries ~1 and tensions ~10 N.
        assert!(r.residual < 1e-12 && m.residual < 1e-12 && c.residual < 1e-12);
    }
}

#[test]
fn seed_circle_reference_null_vectors_and_intervals() {
    let table = [
        (0.0, [0.6581, 0.6128, 0.2642, 0.3486], (3.7850, 30.3906), 0.40),
        (72.0, [0.5064, 0.6219, 0.4938, 0.3361], (2.9752, 32.1573), 0.54),
        (144.0, [0.3827, 0.3176, 0.6048, 0.6220], (3.1483, 32.1557), 0.51),
        (216.0, [0.5526, 0.2045, 0.4375, 0.6792], (4.8889, 29.4453), 0.30),
        (288.0, [0.6733, 0.2967, 0.1931, 0.6491], (5.1798, 29.7040), 0.29),
    ];
    for (s, h_ref, (lo, hi), tf) in table {
        let a = seed_a(s);
        let h = null_vector(&a).unwrap();
        assert!(close(&h, h_ref, 6e-5), "h at s = {s}: {h}"); // 4 printed decimals
        let (l, u) = lambda_interval(&a, &SVector::zeros(), &LIMITS).unwrap();
        // The interval ends are ~30 N / h_i, so rounding in h's 4 decimals moves them by ~1e-3.
        assert!((l - lo).abs() < 2e-3 && (u - hi).abs() < 2e-3, "interval at s = {s}: [{l}, {u}]");
        assert!((crate::workspace::tension_factor(&a) - tf).abs() < 0.005); // 2 printed decimals
    }
}

#[test]
fn seed_s0_reference_wrenches() {
    let a = seed_a(0.0);
    // w = (2 N, -1 N, 50 N mm)
    let wr = w(2.0, -1.0, 50.0);
    assert!(close(&closed_form(&a, &wr, &LIMITS).tensions, [12.4113, 11.8515, 6.7264, 7.3762], REF_TOL));
    let m = exact(&a, &wr, &LIMITS, Choice::MinNorm).unwrap();
    assert!(close(&m.tensions, [1.0000, 1.2252, 2.1452, 1.3311], REF_TOL));
    // w = (0, -15 N, 0): CF feasible.
    let wr = w(0.0, -15.0, 0.0);
    let c = closed_form(&a, &wr, &LIMITS);
    assert!(c.is_feasible() && close(&c.tensions, [8.124, 17.833, 10.589, 2.027], REF_TOL));
    let m = exact(&a, &wr, &LIMITS, Choice::MinNorm).unwrap();
    assert!(close(&m.tensions, [6.184, 16.027, 9.811, 1.000], REF_TOL));
    // w = (-9.03, -8.02, -49.95 N mm): CF infeasible (f4 = -0.085), the exact method is not.
    let wr = w(-9.03, -8.02, -49.95);
    let c = closed_form(&a, &wr, &LIMITS);
    assert_eq!(c.status, TensionStatus::Infeasible(Infeasibility::BelowMin { cable: 3 }));
    assert!(c.residual > 0.01, "clamping must show in the residual");
    for choice in [Choice::ClampedClosedForm, Choice::MinNorm] {
        let e = exact(&a, &wr, &LIMITS, choice).unwrap();
        assert!(e.is_feasible() && close(&e.tensions, [14.185, 19.543, 4.660, 1.000], REF_TOL));
    }
    let (lo, hi) = lambda_interval(&a, &wr, &LIMITS).unwrap();
    assert!((lo - 22.8914).abs() < 2e-3 && (hi - 23.6375).abs() < 2e-3);
    // w = (-6, -12, 0): infeasible for every method.
    let wr = w(-6.0, -12.0, 0.0);
    assert!(!closed_form(&a, &wr, &LIMITS).is_feasible());
    assert!(!improved_closed_form(&a, &wr, &LIMITS).is_feasible());
    for choice in [Choice::ClampedClosedForm, Choice::MinNorm, Choice::Midpoint] {
        let e = exact(&a, &wr, &LIMITS, choice).unwrap();
        assert!(matches!(e.status, TensionStatus::Infeasible(Infeasibility::EmptyInterval { .. })));
        assert!(e.residual > 0.0 && e.margin >= 0.0, "clamped set-points stay in the box");
    }
    let d = dykstra(&a, &wr, &LIMITS, &SVector::zeros(), &DykstraSettings::default());
    assert_eq!(d.status, TensionStatus::Infeasible(Infeasibility::OutsideWrenchSet));
    assert!(matches!(qp(&a, &wr, &LIMITS, &SVector::zeros()).status, TensionStatus::Infeasible(_)));
}

#[test]
fn literal_wiring_is_not_wrench_closure_at_144() {
    let k = inverse(&seed::literal(), &seed::circle_pose((144 as Real).to_radians())).unwrap();
    let h = null_vector(&k.structure).unwrap();
    // Reference unit h = (-0.5470, 0.6180, -0.4015, 0.3970), up to sign (ours sums positive).
    let sign = if h[1] > 0.0 { 1.0 } else { -1.0 };
    assert!(close(&(h * sign), [-0.5470, 0.6180, -0.4015, 0.3970], 6e-5));
    assert!(!wrench_closure(&k.structure));
    let e = exact(&k.structure, &SVector::zeros(), &LIMITS, Choice::ClampedClosedForm).unwrap();
    assert_eq!(e.status, TensionStatus::Infeasible(Infeasibility::NotWrenchClosure));
}

/// Every method's verdict at one pose and wrench.
fn verdicts(a: &SMatrix<Real, 3, 4>, wr: &SVector<Real, 3>, limits: &Limits<4>) -> [bool; 7] {
    let z = SVector::zeros();
    [
        closed_form(a, wr, limits).is_feasible(),
        improved_closed_form(a, wr, limits).is_feasible(),
        exact(a, wr, limits, Choice::ClampedClosedForm).unwrap().is_feasible(),
        exact(a, wr, limits, Choice::MinNorm).unwrap().is_feasible(),
        exact(a, wr, limits, Choice::Midpoint).unwrap().is_feasible(),
        dykstra(a, wr, limits, &z, &DykstraSettings::default()).is_feasible(),
        qp(a, wr, limits, &z).is_feasible(),
    ]
}

#[test]
fn seed_circle_closure_crossed_everywhere_literal_lost_between_131_and_316() {
    let crossed = seed::robot();
    let literal = seed::literal();
    let zero = SVector::zeros();
    let mut lost = Vec::new();
    for tenth in 0..3600 {
        let s = (tenth as Real / 10.0).to_radians();
        let pose = seed::circle_pose(s);
        assert!(wrench_closure(&inverse(&crossed, &pose).unwrap().structure), "crossed at {}", tenth as Real / 10.0);
        let a = inverse(&literal, &pose).unwrap().structure;
        if !wrench_closure(&a) {
            lost.push(tenth);
            // Without closure and with w = 0 no positive tensions exist: every method must say so.
            assert_eq!(verdicts(&a, &zero, &LIMITS), [false; 7], "s = {}", tenth as Real / 10.0);
        }
    }
    // One contiguous arc from about 130.5 to 316.5 degrees (the reference samples at 0.01 degrees).
    let (first, last) = (lost[0] as Real / 10.0, *lost.last().unwrap() as Real / 10.0);
    assert_eq!(lost.len(), lost.last().unwrap() - lost[0] + 1, "the arc is contiguous");
    assert!((first - 130.5).abs() <= 0.6 && (last - 316.5).abs() <= 0.6, "arc [{first}, {last}]");
}

#[test]
fn improved_closed_form_recovers_where_closed_form_fails() {
    // s = 0, w = (-9.03, -8.02, -49.95 N mm): one clamp of cable 4 at f_min gives a feasible square system.
    let a = seed_a(0.0);
    let r = improved_closed_form(&a, &w(-9.03, -8.02, -49.95), &LIMITS);
    assert!(r.is_feasible(), "{:?}", r.status);
    assert!((r.tensions[3] - 1.0).abs() < 1e-12 && r.residual < 1e-12 && r.iterations == 2);
}

#[test]
fn rank_deficient_and_non_finite_inputs_are_reported() {
    let a = SMatrix::<Real, 3, 4>::from_row_slice(&[1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let z = SVector::zeros();
    assert_eq!(closed_form(&a, &z, &LIMITS).status, TensionStatus::RankDeficient);
    assert_eq!(improved_closed_form(&a, &z, &LIMITS).status, TensionStatus::RankDeficient);
    assert_eq!(exact(&a, &z, &LIMITS, Choice::MinNorm).unwrap().status, TensionStatus::RankDeficient);
    let d = dykstra(&a, &z, &LIMITS, &z.insert_row(0, 0.0), &DykstraSettings::default());
    assert_eq!(d.status, TensionStatus::RankDeficient);
    let nan = SVector::from([Real::NAN, 0.0, 0.0]);
    let good = seed_a(0.0);
    assert_eq!(closed_form(&good, &nan, &LIMITS).status, TensionStatus::InvalidInput);
    assert_eq!(improved_closed_form(&good, &nan, &LIMITS).status, TensionStatus::InvalidInput);
    assert_eq!(exact(&good, &nan, &LIMITS, Choice::MinNorm).unwrap().status, TensionStatus::InvalidInput);
    let d = dykstra(&good, &nan, &LIMITS, &SVector::zeros(), &DykstraSettings::default());
    assert_eq!(d.status, TensionStatus::InvalidInput);
    assert_eq!(qp(&good, &nan, &LIMITS, &SVector::zeros()).status, TensionStatus::InvalidInput);
    let wrong = SMatrix::<Real, 2, 4>::zeros();
    assert!(matches!(
        exact(&wrong, &SVector::zeros(), &LIMITS, Choice::MinNorm),
        Err(crate::CoreError::Redundancy { needed: 1, actual: 2 })
    ));
}

/// A random pose in the seed frame (inside the anchors' box, away from its edges) and a random wrench.
fn pose_and_wrench() -> impl Strategy<Value = (SVector<Real, 3>, SVector<Real, 3>)> {
    (
        -(0.6 as Real)..0.45,
        -(0.45 as Real)..0.65,
        -(0.4 as Real)..0.4,
        -(15.0 as Real)..15.0,
        -(15.0 as Real)..15.0,
        -(0.6 as Real)..0.6,
    )
        .prop_map(|(x, y, phi, fx, fy, mz)| (SVector::from([x, y, phi]), SVector::from([fx, fy, mz])))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(600))]

    #[test]
    fn methods_agree_with_the_qp_oracle((pose, wr) in pose_and_wrench()) {
        let robot = seed::robot();
        let Ok(k) = inverse(&robot, &pose) else { return Ok(()) };
        let a = &k.structure;
        let zero = SVector::zeros();
        let oracle = qp(a, &wr, &LIMITS, &zero);
        let min_norm = exact(a, &wr, &LIMITS, Choice::MinNorm).unwrap();
        // The exact method and the QP must agree on feasibility except within the QP's tolerance of the
        // boundary, where the interval is a point; such cases have a tiny interval.
        if oracle.is_feasible() != min_norm.is_feasible() {
            let width = lambda_interval(a, &wr, &LIMITS).map_or(0.0, |(l, u)| u - l);
            prop_assert!(width < 1e-5, "disagreement with a {width} N wide interval");
            return Ok(());
        }
        prop_assume!(oracle.is_feasible());
        // Exact minimum norm equals the QP optimum within 1e-6 N (the QP is solved to 1e-10).
        prop_assert!((min_norm.tensions - oracle.tensions).abs().max() < 1e-6,
            "min-norm {} vs QP {}", min_norm.tensions, oracle.tensions);
        for r in [&min_norm, &exact(a, &wr, &LIMITS, Choice::ClampedClosedForm).unwrap(),
                  &exact(a, &wr, &LIMITS, Choice::Midpoint).unwrap()] {
            // Equilibrium to rounding (1e-9 as issue 2 asks) and bounds honoured exactly.
            prop_assert!(r.residual < 1e-9);
            prop_assert!(r.margin >= -1e-9);
        }
        // The general no_std method agrees with the QP on the same problem.
        let d = dykstra(a, &wr, &LIMITS, &zero, &DykstraSettings::default());
        prop_assert!(d.is_feasible(), "{:?}", d.status);
        prop_assert!((d.tensions - oracle.tensions).abs().max() < 1e-6);
        prop_assert!(d.residual < 1e-9 && d.margin >= -1e-9);
        // Clamped CF equals CF wherever CF is feasible (to rounding: both are the same projection).
        let cf = closed_form(a, &wr, &LIMITS);
        let ccf = exact(a, &wr, &LIMITS, Choice::ClampedClosedForm).unwrap();
        if cf.is_feasible() {
            prop_assert!((cf.tensions - ccf.tensions).abs().max() < 1e-9);
            prop_assert!(cf.residual < 1e-9);
        }
        // Dykstra towards f_m lands on the clamped CF (the same convex problem for r = 1).
        let dm = dykstra(a, &wr, &LIMITS, &LIMITS.mean(), &DykstraSettings::default());
        prop_assert!((dm.tensions - ccf.tensions).abs().max() < 1e-6);
        let icf = improved_closed_form(a, &wr, &LIMITS);
        if icf.is_feasible() {
            prop_assert!(icf.residual < 1e-9 && icf.margin >= -1e-9);
        }
    }

    #[test]
    fn dykstra_agrees_with_the_qp_at_redundancy_two((pose, wr) in pose_and_wrench()) {
        // The seed as a planar point (2T) has r = 2, where no closed form is exact.
        use crate::pattern::PlanarPoint;
        let cables = *seed::robot().cables();
        let robot = crate::Robot::<PlanarPoint, 2, 4>::new(cables).unwrap();
        let p2 = SVector::from([pose[0], pose[1]]);
        let Ok(k) = inverse(&robot, &p2) else { return Ok(()) };
        let w2 = SVector::from([wr[0], wr[1]]);
        let oracle = qp(&k.structure, &w2, &LIMITS, &SVector::zeros());
        prop_assume!(oracle.is_feasible());
        let d = dykstra(&k.structure, &w2, &LIMITS, &SVector::zeros(), &DykstraSettings::default());
        prop_assert!(d.is_feasible(), "{:?}", d.status);
        prop_assert!(d.residual < 1e-9 && d.margin >= -1e-9);
        // Both solve min |f|^2 over the same convex set, whose minimiser f* is the projection of 0:
        // any feasible f has |f|^2 >= |f*|^2 + |f - f*|^2. Dykstra's polished answer is exact to
        // rounding; the interior-point QP stops a little inside the bounds (seen: 2.5e-6 N off an
        // active bound at r = 2), or a little outside them (its constraints hold to ~1e-10 N, which
        // moves |f|^2 of ~250 N^2 by ~1e-9). So Dykstra's norm is at most the QP's, and the two differ
        // by no more than the QP's own suboptimality allows, within a relative 1e-9 of |f|^2.
        let (nd, nq) = (d.tensions.norm_squared(), oracle.tensions.norm_squared());
        let tol = 1e-9 * (1.0 + nq);
        prop_assert!(nd <= nq + tol, "Dykstra |f|^2 {nd} above the QP's {nq}");
        prop_assert!((d.tensions - oracle.tensions).norm_squared() <= (nq - nd).max(0.0) + tol,
            "Dykstra {} vs QP {}", d.tensions, oracle.tensions);
    }
}

#[test]
fn crossed_limits_are_invalid_input_for_every_method_not_a_panic() {
    // The seed's 1..20 N narrowed by 10 N on each side: [11, 10] N, which `Limits::try_narrowed` refuses.
    let crossed = LIMITS.narrowed(10.0);
    let a = seed_a(0.0);
    let z = SVector::zeros();
    let results = [
        closed_form(&a, &z, &crossed),
        improved_closed_form(&a, &z, &crossed),
        exact(&a, &z, &crossed, Choice::ClampedClosedForm).unwrap(),
        dykstra(&a, &z, &crossed, &z4(), &DykstraSettings::default()),
        qp(&a, &z, &crossed, &z4()),
    ];
    for r in results {
        assert_eq!(r.status, TensionStatus::InvalidInput);
    }
    assert!(matches!(LIMITS.try_narrowed(10.0), Err(crate::CoreError::TensionMargin { cable: 0, .. })));
}

fn z4() -> SVector<Real, 4> {
    SVector::zeros()
}
