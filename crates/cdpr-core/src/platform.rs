//! The platform as the planner takes it: mass, inertia, centre of mass and gravity, and the wrench its
//! weight and motion put on the cables.
//!
//! Statics are `A f + w = 0` with `w` the external wrench on the platform. Moving at acceleration `a`
//! under gravity `g`, d'Alembert's principle adds the weight and the inertial force to it:
//! `w = [m (g - a) ; (R c) x m g - I_w alpha]` on the pattern's axes, where `c` is the centre of mass
//! in the platform frame and `I_w = R I R^T` the inertia in world axes. The moment of `-m a` about the
//! origin when `c` is offset, and the gyroscopic term, are left out: at the speeds of these robots
//! (under 0.5 m/s, under 3 rad/s) they are below the tension sensing's resolution.
use crate::Real;
use nalgebra::{Matrix3, SVector, Vector3};

use crate::pattern::MotionPattern;

/// What the planner takes the platform to be. `gravity` zero is a horizontal table (the seed).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(from = "[Real; 13]", into = "[Real; 13]")
)]
pub struct Platform {
    /// Mass, kg.
    pub mass: Real,
    /// Inertia about the centre of mass in the platform frame, kg m^2 (zero for point patterns).
    pub inertia: Matrix3<Real>,
    /// Centre of mass in the platform frame, m.
    pub center_of_mass: Vector3<Real>,
    /// Gravitational acceleration in the world frame, m/s^2; zero when the platform moves on a
    /// horizontal table.
    pub gravity: Vector3<Real>,
}

/// On the firmware link: mass, the inertia's upper triangle (xx, yy, zz, xy, xz, yz; it is
/// symmetric), centre of mass, gravity as one flat array: one small deserializer where nalgebra's
/// nested ones cost the ATmega2560 stack, and a `Cycle` frame within the link's 160 bytes.
impl From<[Real; 13]> for Platform {
    fn from(v: [Real; 13]) -> Self {
        Platform {
            mass: v[0],
            inertia: Matrix3::new(v[1], v[4], v[5], v[4], v[2], v[6], v[5], v[6], v[3]),
            center_of_mass: Vector3::new(v[7], v[8], v[9]),
            gravity: Vector3::new(v[10], v[11], v[12]),
        }
    }
}

impl From<Platform> for [Real; 13] {
    fn from(p: Platform) -> Self {
        let i = &p.inertia;
        let (c, g) = (&p.center_of_mass, &p.gravity);
        [p.mass, i[(0, 0)], i[(1, 1)], i[(2, 2)], i[(0, 1)], i[(0, 2)], i[(1, 2)], c.x, c.y, c.z, g.x, g.y, g.z]
    }
}

impl Platform {
    /// A platform on a horizontal table: mass `mass`, inertia `inertia` about the normal (planar
    /// pose), centre of mass at the origin.
    pub fn on_table(mass: Real, inertia: Real) -> Self {
        Platform {
            mass,
            inertia: Matrix3::from_diagonal(&Vector3::new(inertia, inertia, inertia)),
            center_of_mass: Vector3::zeros(),
            gravity: Vector3::zeros(),
        }
    }

    /// A platform of `mass` kg on a table for a robot file without `[platform]`: turning (where
    /// pattern `P` turns) like the seed's plate scaled to that mass.
    pub fn table_like_seed<P: MotionPattern<N>, const N: usize>(mass: Real) -> Self {
        let turns = P::AXES.iter().any(|&a| a >= 3);
        let inertia = if turns { mass * crate::seed::PLATFORM_INERTIA / crate::seed::PLATFORM_MASS } else { 0.0 };
        Self::on_table(mass, inertia)
    }

    /// The seed's platform: the 0.1 kg plate on its table.
    pub fn seed() -> Self {
        Self::on_table(crate::seed::PLATFORM_MASS, crate::seed::PLATFORM_INERTIA)
    }

    /// Names the first field that is not finite or out of range (mass and inertia's diagonal >= 0;
    /// `platform` for the centre of mass and gravity).
    pub fn check(&self) -> Result<(), (&'static str, Real)> {
        if !(self.mass >= 0.0 && self.mass.is_finite()) {
            return Err(("mass", self.mass));
        }
        if let Some(x) = self.inertia.iter().find(|x| !x.is_finite()) {
            return Err(("inertia", *x));
        }
        if let Some(x) = (0..3).map(|i| self.inertia[(i, i)]).find(|x| *x < 0.0) {
            return Err(("inertia", x));
        }
        // One name for the centre of mass and gravity: on the ATmega2560 every field name is a string
        // in RAM, and the robot file's checks name the key before a configuration gets here.
        if let Some(x) = self.center_of_mass.iter().chain(self.gravity.iter()).find(|x| !x.is_finite()) {
            return Err(("platform", *x));
        }
        Ok(())
    }

    /// True when gravity acts in the plane or space the platform moves in.
    pub fn has_gravity(&self) -> bool {
        self.gravity.iter().any(|g| *g != 0.0)
    }

    /// The platform's weight as an external wrench on the pattern's axes at `pose`: `m g` and, with an
    /// offset centre of mass, its moment `(R c) x m g`.
    pub fn weight<P: MotionPattern<N>, const N: usize>(&self, pose: &SVector<Real, N>) -> SVector<Real, N> {
        self.wrench::<P, N>(pose, &SVector::zeros())
    }

    /// The external wrench on the platform moving with pose acceleration `acceleration` at `pose`:
    /// the weight and d'Alembert's inertial wrench (see the module's doc for what is left out).
    // Out of line: inlined into the control cycle, its temporaries would stay in the cycle's frame
    // while the controller runs below it (on the ATmega2560, stack is what runs out).
    #[inline(never)]
    pub fn wrench<P: MotionPattern<N>, const N: usize>(
        &self,
        pose: &SVector<Real, N>,
        acceleration: &SVector<Real, N>,
    ) -> SVector<Real, N> {
        // The acceleration in spatial coordinates (linear, then angular) on the axes the pattern has;
        // Euler-angle accelerations map to the angular one through T(x) (the T' x' term is dropped
        // with the gyroscopic one).
        let acceleration = if P::IDENTITY_RATE_MAP { *acceleration } else { P::rate_map(pose) * acceleration };
        let mut acc6 = SVector::<Real, 6>::zeros();
        for (i, &axis) in P::AXES.iter().enumerate() {
            acc6[axis] = acceleration[i];
        }
        let linear = Vector3::new(acc6[0], acc6[1], acc6[2]);
        let angular = Vector3::new(acc6[3], acc6[4], acc6[5]);
        let force = (self.gravity - linear) * self.mass;
        let mut moment = Vector3::zeros();
        if P::PLANAR {
            // In the plane only m_z is controlled and the rotation is about z: no matrix products
            // (the ATmega2560 runs this every cycle).
            if P::AXES.iter().any(|&a| a >= 3) {
                // A centre of mass at the origin (the seed's) has no arm: no rotation to compute.
                let mut weight_moment = 0.0;
                if self.center_of_mass.x != 0.0 || self.center_of_mass.y != 0.0 {
                    let (_, rot) = P::placement(pose);
                    let arm = P::arm(&rot, &self.center_of_mass);
                    let weight = self.gravity * self.mass;
                    weight_moment = arm.x * weight.y - arm.y * weight.x;
                }
                moment.z = weight_moment - self.inertia[(2, 2)] * angular.z;
            }
        } else if P::AXES.iter().any(|&a| a >= 3) {
            let (_, rot) = P::placement(pose);
            let arm = rot * self.center_of_mass;
            let inertia_world = rot * self.inertia * rot.transpose();
            moment = arm.cross(&(self.gravity * self.mass)) - inertia_world * angular;
        }
        P::select(&SVector::<Real, 6>::new(force.x, force.y, force.z, moment.x, moment.y, moment.z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{PlanarPoint, PlanarPose, SpatialPoint, SpatialPose};

    // Every expected value below is worked by hand from w = [m (g - a) ; c_w x m g - I alpha].
    const EPS: Real = 1e-12;

    fn plotter() -> Platform {
        Platform { gravity: Vector3::new(0.0, -9.81, 0.0), ..Platform::on_table(0.25, 0.0) }
    }

    #[test]
    fn a_point_on_a_wall_weighs_m_g_downward_and_accelerating_up_adds_m_a() {
        let w = plotter().weight::<PlanarPoint, 2>(&SVector::from([0.1, -0.3]));
        assert!((w - SVector::from([0.0, -0.25 * 9.81])).norm() < EPS, "{w}");
        let w = plotter().wrench::<PlanarPoint, 2>(&SVector::from([0.1, -0.3]), &SVector::from([0.5, 2.0]));
        assert!((w - SVector::from([-0.125, -0.25 * 11.81])).norm() < EPS, "{w}");
    }

    #[test]
    fn the_seed_on_its_table_keeps_the_per_axis_inertial_wrench() {
        let p = Platform::on_table(0.12, 2e-4);
        let w = p.wrench::<PlanarPose, 3>(&SVector::from([0.1, 0.0, 0.3]), &SVector::from([1.0, -2.0, 5.0]));
        assert!((w - SVector::from([-0.12, 0.24, -1e-3])).norm() < EPS, "{w}");
        assert!(!p.has_gravity());
    }

    #[test]
    fn an_offset_centre_of_mass_turns_with_the_platform() {
        // c = (0.1, 0) m on a platform turned by 90 degrees lies at (0, 0.1) in the world: under
        // g = -9.81 y its weight has no moment; turned by 0 the arm is (0.1, 0) and m_z = 0.1 * -m g.
        let p = Platform { center_of_mass: Vector3::new(0.1, 0.0, 0.0), ..plotter() };
        let level = p.weight::<PlanarPose, 3>(&SVector::from([0.0, 0.0, 0.0]));
        assert!((level - SVector::from([0.0, -0.25 * 9.81, -0.1 * 0.25 * 9.81])).norm() < EPS, "{level}");
        let turned = p.weight::<PlanarPose, 3>(&SVector::from([0.0, 0.0, core::f64::consts::FRAC_PI_2 as Real]));
        assert!(turned[2].abs() < 1e-12, "{turned}");
    }

    #[test]
    fn spatial_weights_act_along_gravity_with_the_inertia_in_world_axes() {
        let g = Vector3::new(0.0, 0.0, -9.81);
        let point = Platform { gravity: g, ..Platform::on_table(1.0, 0.0) };
        let w = point.weight::<SpatialPoint, 3>(&SVector::from([0.2, 0.1, 0.5]));
        assert!((w - SVector::from([0.0, 0.0, -9.81])).norm() < EPS, "{w}");
        // A body with I = diag(1, 2, 3) turned by 90 degrees about z (alpha): its y axis is the world's
        // -x. At alpha = 90 degrees, beta'' = 1 is an angular acceleration of Rz(alpha) e_y = -e_x, so it
        // meets Iyy = 2 and takes the moment -I_w alpha = (2, 0, 0).
        let body = Platform {
            inertia: Matrix3::from_diagonal(&Vector3::new(1.0, 2.0, 3.0)),
            center_of_mass: Vector3::new(0.0, 0.0, -0.05),
            gravity: g,
            mass: 2.0,
        };
        let pose = SVector::from([0.0, 0.0, 0.5, core::f64::consts::FRAC_PI_2 as Real, 0.0, 0.0]);
        let w = body.weight::<SpatialPose, 6>(&pose);
        // The centre of mass hangs straight below the origin: the weight has no moment.
        assert!((w - SVector::from([0.0, 0.0, -19.62, 0.0, 0.0, 0.0])).norm() < EPS, "{w}");
        let acc = SVector::from([0.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
        let w = body.wrench::<SpatialPose, 6>(&pose, &acc);
        assert!((w - SVector::from([0.0, 0.0, -19.62, 2.0, 0.0, 0.0])).norm() < 1e-12, "{w}");
    }
}
