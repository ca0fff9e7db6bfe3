//! Swivelling exit pulleys: the exit point and the pulley-corrected cable length.
//!
//! After Pott (ARK 2012) and the ISW implementation (cdpr-math.md section 8): the pulley of radius r
//! swivels about an axis through the nominal anchor a, along which the cable arrives. The seed's exit
//! device (a pulley below a turntable that follows the platform) is this model with a vertical axis.
use crate::Real;
use nalgebra::{Matrix3, Vector3};

use crate::math::{acos, atan, atan2, cos, sin, sqrt};

/// A swivelling exit pulley.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Pulley {
    /// Pulley radius, m.
    pub radius: Real,
    /// Orientation of the pulley frame in the world; its z axis is the swivel axis, pointing along the
    /// incoming cable away from the winch.
    pub frame: Matrix3<Real>,
}

/// Where a cable leaves its pulley.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PulleyExit {
    /// Exit point C in the world, m.
    pub exit: Vector3<Real>,
    /// Free length from C to the attachment, m.
    pub free_length: Real,
    /// Wrap angle on the pulley, rad.
    pub wrap: Real,
}

impl Pulley {
    /// A pulley whose swivel axis is `axis` (world frame, any length > 0).
    pub fn with_axis(radius: Real, axis: Vector3<Real>) -> Option<Self> {
        let z = axis.try_normalize(1e-12)?;
        // Any x axis perpendicular to z will do: the swivel angle is measured from it but drops out.
        let helper = if z.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let x = (helper - z * z.dot(&helper)).normalize();
        let y = z.cross(&x);
        Some(Pulley { radius, frame: Matrix3::from_columns(&[x, y, z]) })
    }

    /// The swivel axis (unit vector, world frame).
    pub fn axis(&self) -> Vector3<Real> {
        self.frame.column(2).into_owned()
    }

    /// Exit point and lengths for an attachment point `b` (world) and anchor `a` on the swivel axis.
    /// Returns `None` if `b` lies inside the pulley circle, where no tangent exists.
    pub fn exit(&self, anchor: &Vector3<Real>, b: &Vector3<Real>) -> Option<PulleyExit> {
        let r = self.radius;
        let v = self.frame.transpose() * (b - anchor);
        let gamma = atan2(v.y, v.x);
        let (sg, cg) = (sin(gamma), cos(gamma));
        // v rotated into the pulley plane (x-z plane of the swivelled frame).
        let vp = Vector3::new(cg * v.x + sg * v.y, -sg * v.x + cg * v.y, v.z);
        let m = vp - Vector3::new(r, 0.0, 0.0);
        let rho2 = m.norm_squared();
        if !(rho2 > r * r) {
            return None;
        }
        let lf = sqrt(rho2 - r * r);
        let phi_c = atan2(m.z, m.x) + atan(lf / r);
        let u = Vector3::new(cos(phi_c), 0.0, sin(phi_c));
        let rz = Matrix3::new(cg, -sg, 0.0, sg, cg, 0.0, 0.0, 0.0, 1.0);
        let exit = anchor + self.frame * rz * (Vector3::new(r, 0.0, 0.0) + u * r);
        // Wrap angle: from the entry point (direction -e_x from the centre) round to the exit direction u.
        let wrap = acos(-u.x);
        Some(PulleyExit { exit, free_length: lf, wrap })
    }
}
