//! The plant's physics for every motion pattern: energy without damping, rest where the statics say.

use cdpr_core::description::Description;
use cdpr_core::nalgebra::{Matrix3, SVector, Vector3};
use cdpr_core::pattern::MotionPattern;
use cdpr_core::robot::Robot;

use crate::plant::{ModelErrors, Plant, PlantConfig, ServoModel};

fn example(name: &str) -> Description {
    let path = format!("{}/../../examples/robots/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Description::from_path(std::path::Path::new(&path)).unwrap()
}

/// The file's platform on drums that never turn (a stiction band of 1e9 N), with exact geometry and
/// no disturbance; `damped` keeps the seed's cable damping and drag, else there is none.
fn locked(d: &Description, damped: bool) -> PlantConfig {
    let platform = match d.pattern.as_str() {
        "spatial-pose" => d.platform_model::<cdpr_core::SpatialPose, 6>(),
        "spatial-point" => d.platform_model::<cdpr_core::SpatialPoint, 3>(),
        _ => d.platform_model::<cdpr_core::PlanarPoint, 2>(),
    }
    .unwrap()
    .unwrap();
    let base = PlantConfig::for_platform(&platform);
    PlantConfig {
        errors: ModelErrors::NONE,
        disturbance: 0.0,
        cable_damping: if damped { base.cable_damping } else { 0.0 },
        viscous: if damped { base.viscous } else { 0.0 },
        servo: ServoModel { stiction: 1e9, load_noise: 0.0, ..ServoModel::default() },
        ..base
    }
}

/// Pushes the platform with `kick` (N) for 20 ms, lets it go, and returns the energy after the kick
/// and its largest departure from it over `seconds`.
fn kicked<const M: usize, P: MotionPattern<N>, const N: usize>(
    plant: &mut Plant<M, P, N>,
    kick: Vector3<f64>,
    seconds: f64,
) -> (f64, f64, f64) {
    let e0 = plant.energy().unwrap();
    plant.apply_force(kick);
    plant.advance(0.02).unwrap();
    plant.apply_force(Vector3::zeros());
    let e1 = plant.energy().unwrap();
    let mut worst = 0.0f64;
    for _ in 0..(seconds / 1e-3) as usize {
        plant.advance(1e-3).unwrap();
        worst = worst.max((plant.energy().unwrap() - e1).abs());
    }
    (e1 - e0, worst, e1)
}

/// The residual of the platform's statics, written out here (not the core's structure matrix): the
/// true cables' forces `f_i u_i` at the attachments `p + R b_i`, the weight `m g` at `p + R c`.
fn residual<const M: usize, P: MotionPattern<N>, const N: usize>(
    plant: &Plant<M, P, N>,
    truth: &Robot<P, N, M>,
) -> (f64, f64) {
    let c = plant.config();
    let pose = plant.true_pose();
    let (p, _) = P::placement(&pose);
    let rot = plant.true_rotation();
    let (mut force, mut moment) = (c.gravity * c.mass, (rot * c.center_of_mass).cross(&(c.gravity * c.mass)));
    for i in 0..M {
        let arm = rot * truth.cable(i).attachment;
        let along = truth.cable(i).anchor - p - arm;
        let f = plant.tensions()[i] * along / along.norm();
        force += f;
        moment += arm.cross(&f);
    }
    // Only the pattern's axes are balanced (a planar robot's table takes z and the tilts).
    let (mut fmax, mut mmax) = (0.0f64, 0.0f64);
    for &a in P::AXES.iter() {
        if a < 3 { fmax = fmax.max(force[a].abs()) } else { mmax = mmax.max(moment[a - 3].abs()) }
    }
    (fmax, mmax)
}

#[test]
fn a_spatial_body_on_locked_drums_keeps_its_energy_without_damping() {
    let d = example("ipanema-8");
    let model = d.build::<cdpr_core::SpatialPose, 6, 8>().unwrap();
    let start = SVector::<f64, 6>::from([0.02, -0.01, 0.03, 0.3, 0.2, -0.1]);
    for (what, config) in [
        ("the file's cube", locked(&d, false)),
        (
            "an offset centre of mass and unequal inertias (gyroscopic terms)",
            PlantConfig {
                center_of_mass: Vector3::new(0.01, -0.005, -0.03),
                inertia: Matrix3::from_diagonal(&Vector3::new(0.0025, 0.0017, 0.0011)),
                ..locked(&d, false)
            },
        ),
    ] {
        let mut plant = Plant::new(&model, config, start).unwrap();
        let (kick, worst, _) = kicked(&mut plant, Vector3::new(3.0, -2.0, 4.0), 1.0);
        assert!(kick > 1e-4, "{what}: the kick put {kick} J in");
        // Semi-implicit Euler is symplectic for the springs: its energy error oscillates with the
        // stiffest mode (omega h ~ 0.03 at EA/L ~ 1e4 N/m, h = 0.1 ms) and does not drift; the
        // explicit gyroscopic term and slack switching add O(h). 5 % of the kick bounds both.
        assert!(worst < 0.05 * kick, "{what}: energy moved {worst} J of a {kick} J kick");
        assert!(plant.true_velocity().norm() > 1e-3, "{what}: still moving without damping");
    }
}

#[test]
fn a_point_mass_on_locked_drums_keeps_its_energy_without_damping() {
    let d = example("hangprinter");
    let model = d.build::<cdpr_core::SpatialPoint, 3, 4>().unwrap();
    let mut plant = Plant::new(&model, locked(&d, false), SVector::from([0.05, 0.1, 0.4])).unwrap();
    let (kick, worst, _) = kicked(&mut plant, Vector3::new(4.0, 3.0, 5.0), 1.0);
    assert!(kick > 1e-4, "{kick}");
    // As above: symplectic springs, slack switching; 5 % of the kick.
    assert!(worst < 0.05 * kick, "energy moved {worst} J of a {kick} J kick");
}

#[test]
fn damped_platforms_come_to_rest_where_their_statics_balance() {
    fn settle<const M: usize, P: MotionPattern<N>, const N: usize>(
        name: &str,
        model: Robot<P, N, M>,
        config: PlantConfig,
        start: SVector<f64, N>,
    ) {
        let mut plant = Plant::new(&model, config, start).unwrap();
        plant.apply_force(Vector3::new(3.0, -2.0, if P::PLANAR { 0.0 } else { 2.0 }));
        plant.advance(0.05).unwrap();
        plant.apply_force(Vector3::zeros());
        plant.advance(4.0).unwrap();
        // Cable damping (5 N s/m) and drag damp every mode within a few tenths of a second: after
        // 4 s the platform is still to 1 mm/s and its statics balance to 1 mN and 0.1 mN m.
        assert!(plant.true_velocity().norm() < 1e-3, "{name}: still moving {}", plant.true_velocity());
        let (f, m) = residual(&plant, plant.truth());
        assert!(f < 1e-3 && m < 1e-4, "{name}: residual {f} N, {m} N m");
        assert!(plant.tensions().min() > 0.0, "{name}: a cable went slack at rest {}", plant.tensions());
    }
    let d = example("ipanema-8");
    settle(
        "ipanema-8",
        d.build::<cdpr_core::SpatialPose, 6, 8>().unwrap(),
        locked(&d, true),
        SVector::from([0.02, -0.01, 0.03, 0.3, 0.2, -0.1]),
    );
    let d = example("hangprinter");
    settle(
        "hangprinter",
        d.build::<cdpr_core::SpatialPoint, 3, 4>().unwrap(),
        locked(&d, true),
        SVector::from([0.05, 0.1, 0.4]),
    );
    let d = example("wall-plotter");
    settle(
        "wall-plotter",
        d.build::<cdpr_core::PlanarPoint, 2, 2>().unwrap(),
        locked(&d, true),
        SVector::from([0.15, -0.5]),
    );
    let d = example("maslow");
    settle("maslow", d.build::<cdpr_core::PlanarPoint, 2, 4>().unwrap(), locked(&d, true), SVector::from([0.1, -0.1]));
}

#[test]
fn zyz_angles_give_back_the_rotation_they_are_read_from_even_at_beta_zero() {
    for (a, b, g) in [(0.3, 0.7, -1.1), (-2.0, 2.9, 0.4), (0.5, 0.0, 0.25), (1.0, 1e-9, -0.3)] {
        let r = cdpr_core::SpatialPose::rotation(a, b, g);
        let (a2, b2, g2) = crate::plant::zyz_angles(&r);
        // atan2 of exact products: agreement to rounding (1e-15), plus beta's own near 0 (1e-9).
        let back = cdpr_core::SpatialPose::rotation(a2, b2, g2);
        assert!((back - r).abs().max() < 1e-8, "{a} {b} {g} -> {a2} {b2} {g2}");
    }
}
