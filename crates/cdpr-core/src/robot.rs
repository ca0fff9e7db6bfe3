//! The robot model: frame anchors, platform attachments, cable limits and winches, validated once.
//!
//! A [`Robot`] is immutable after [`Robot::new`]; the algorithms take it by reference together with
//! explicit per-call inputs (the Model/Data split of Pinocchio).
#![allow(
    clippy::neg_cmp_op_on_partial_ord,
    reason = "`!(x > y)` is also true for NaN: that is how these checks refuse NaN, and why they are written so"
)]

use crate::Real;
use core::marker::PhantomData;

use nalgebra::{SVector, Vector3};

use crate::error::ModelError;
use crate::limits::Limits;
use crate::pattern::MotionPattern;
use crate::pulley::Pulley;
use crate::winch::Winch;

/// One cable: where it leaves the frame, where it holds the platform, its limits and its winch.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Cable {
    /// Anchor a_i, the exit point on the frame, world frame, m. With a pulley it is the point on the
    /// swivel axis where the cable meets the pulley.
    pub anchor: Vector3<Real>,
    /// Attachment b_i on the platform, platform frame, m.
    pub attachment: Vector3<Real>,
    /// Optional swivelling exit pulley.
    pub pulley: Option<Pulley>,
    /// Smallest allowed tension, N.
    pub f_min: Real,
    /// Largest allowed tension, N.
    pub f_max: Real,
    /// Shortest allowed length, m.
    pub length_min: Real,
    /// Longest allowed length, m.
    pub length_max: Real,
    /// Axial stiffness EA, N (cable stiffness is EA / L).
    pub ea: Real,
    /// The winch that winds this cable.
    pub winch: Winch,
}

/// A cable robot with motion pattern `P` (`N` degrees of freedom) and `M` cables.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot<P: MotionPattern<N>, const N: usize, const M: usize> {
    cables: [Cable; M],
    layout: Layout,
    limits: Limits<M>,
    frame_min: Vector3<Real>,
    frame_max: Vector3<Real>,
    characteristic_length: Real,
    /// Anchors and attachments packed for the IK loop, and whether any cable has a pulley.
    anchors: [Vector3<Real>; M],
    attachments: [Vector3<Real>; M],
    pulleys: bool,
    /// Each winch's `length_per_step`, computed once (see [`Robot::winch_steps`]).
    length_per_step: [Real; M],
    _pattern: PhantomData<P>,
}

/// What a robot needs besides its cables: the box the platform works in, and whether gravity holds the
/// platform against the cables.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Layout {
    /// The working box, lower and upper corner (world frame, m); by default the anchors' bounding box.
    /// A wall plotter gives it: its two anchors lie on one line above the region it draws in.
    pub frame: Option<(Vector3<Real>, Vector3<Real>)>,
    /// True when the platform's weight pulls against the cables, so that n cables can hold n degrees
    /// of freedom (a suspended robot); otherwise at least n + 1 are needed.
    pub suspended: bool,
}

impl<P: MotionPattern<N>, const N: usize, const M: usize> Robot<P, N, M> {
    /// Validates and builds a fully constrained robot whose frame is its anchors' bounding box. Errors
    /// name the cable (counted from 1) and the field.
    pub fn new(cables: [Cable; M]) -> Result<Self, ModelError> {
        Self::with_layout(cables, &Layout::default())
    }

    /// Validates and builds a robot with a given frame box or held by gravity ([`Layout`]).
    pub fn with_layout(cables: [Cable; M], layout: &Layout) -> Result<Self, ModelError> {
        let needed = if layout.suspended { N } else { N + 1 };
        if M < needed {
            return Err(ModelError::TooFewCables { cables: M, dof: N });
        }
        for (i, c) in cables.iter().enumerate() {
            validate_cable(i, c)?;
        }
        // Anchors on one line cannot pull the platform off that line; gravity can, in the box it is
        // given.
        if anchors_collinear(&cables) && !(layout.suspended && layout.frame.is_some()) {
            return Err(ModelError::CollinearAnchors);
        }
        let mut frame_min = cables[0].anchor;
        let mut frame_max = cables[0].anchor;
        let mut reach = 0.0 as Real;
        for c in &cables {
            frame_min = frame_min.inf(&c.anchor);
            frame_max = frame_max.sup(&c.anchor);
            reach = reach.max(c.attachment.norm());
        }
        if let Some((lo, hi)) = layout.frame {
            if !lo.iter().chain(hi.iter()).all(|x| x.is_finite()) {
                return Err(ModelError::NotFinite { cable: None, field: "frame" });
            }
            // The box must have size along every axis the platform translates in.
            for &axis in P::AXES.iter().filter(|a| **a < 3) {
                if !(hi[axis] > lo[axis]) {
                    let field = ["frame width (x)", "frame height (y)", "frame depth (z)"][axis];
                    return Err(ModelError::NotPositive {
                        cable: None,
                        field,
                        value: (hi[axis] - lo[axis]) * 1e3,
                        unit: "mm",
                    });
                }
            }
            (frame_min, frame_max) = (lo, hi);
        }
        let limits =
            Limits { f_min: SVector::from_fn(|i, _| cables[i].f_min), f_max: SVector::from_fn(|i, _| cables[i].f_max) };
        // The characteristic length turns moments into forces where margins mix the two (section 1 of
        // cdpr-math.md); the platform's reach is the natural one, with a floor for point platforms.
        let characteristic_length = if reach > 1e-6 { reach } else { 1.0 };
        Ok(Robot {
            anchors: core::array::from_fn(|i| cables[i].anchor),
            attachments: core::array::from_fn(|i| cables[i].attachment),
            pulleys: cables.iter().any(|c| c.pulley.is_some()),
            length_per_step: core::array::from_fn(|i| cables[i].winch.length_per_step()),
            cables,
            limits,
            frame_min,
            frame_max,
            characteristic_length,
            layout: *layout,
            _pattern: PhantomData,
        })
    }

    /// The cables, in order.
    pub fn cables(&self) -> &[Cable; M] {
        &self.cables
    }

    /// All anchors, world frame, m.
    pub fn anchors(&self) -> &[Vector3<Real>; M] {
        &self.anchors
    }

    /// All attachments, platform frame, m.
    pub fn attachments(&self) -> &[Vector3<Real>; M] {
        &self.attachments
    }

    /// True if any cable leaves its anchor over a pulley.
    pub fn has_pulleys(&self) -> bool {
        self.pulleys
    }

    /// Cable i.
    pub fn cable(&self, i: usize) -> &Cable {
        &self.cables[i]
    }

    /// Winch goal of cable `i`, whole steps, for a rest length in m ([`Winch::steps`], with the
    /// winch's length per step computed once at [`Robot::new`]: the control cycle's hot path).
    #[inline]
    pub fn winch_steps(&self, i: usize, length: Real) -> Result<i32, crate::CoreError> {
        self.cables[i].winch.steps_at(i, length, self.length_per_step[i])
    }

    /// Rest length of cable `i`, m, for its servo's reading in steps ([`Winch::length`], as
    /// [`Robot::winch_steps`]).
    #[inline]
    pub fn winch_length(&self, i: usize, steps: i32) -> Real {
        self.cables[i].winch.length_at(steps as Real, self.length_per_step[i])
    }

    /// Tension limits of all cables.
    pub fn limits(&self) -> &Limits<M> {
        &self.limits
    }

    /// The frame box and suspension it was built with.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Lower corner of the frame (the anchors' bounding box, or the box the file gives), m.
    pub fn frame_min(&self) -> Vector3<Real> {
        self.frame_min
    }

    /// Upper corner of the frame, m.
    pub fn frame_max(&self) -> Vector3<Real> {
        self.frame_max
    }

    /// Length, m, that converts moments to forces in mixed-unit margins: the platform's reach.
    pub fn characteristic_length(&self) -> Real {
        self.characteristic_length
    }

    /// Axial stiffness EA of every cable, N.
    pub fn axial_stiffness(&self) -> SVector<Real, M> {
        SVector::from_fn(|i, _| self.cables[i].ea)
    }

    /// The redundancy r = m - n.
    pub const fn redundancy(&self) -> usize {
        M - N
    }

    /// The same robot with cable i's winch replaced (homing sets the zero of each winch).
    pub fn with_winch(&self, i: usize, winch: Winch) -> Result<Self, ModelError> {
        let mut cables = self.cables;
        cables[i].winch = winch;
        Self::with_layout(cables, &self.layout)
    }

    /// The anchors' centroid with zero orientation: a cold-start guess for forward kinematics.
    pub fn centre_pose(&self) -> SVector<Real, N> {
        let c = (self.frame_min + self.frame_max) * 0.5;
        SVector::from_fn(|i, _| match P::AXES[i] {
            a @ 0..=2 => c[a],
            _ => 0.0,
        })
    }
}

fn validate_cable(i: usize, c: &Cable) -> Result<(), ModelError> {
    let cable = Some(i);
    let vectors = [("anchor", c.anchor), ("attachment", c.attachment)];
    for (field, v) in vectors {
        if !v.iter().all(|x| x.is_finite()) {
            return Err(ModelError::NotFinite { cable, field });
        }
    }
    let scalars = [
        ("f_min", c.f_min),
        ("f_max", c.f_max),
        ("length_min", c.length_min),
        ("length_max", c.length_max),
        ("ea", c.ea),
    ];
    for (field, v) in scalars {
        if !v.is_finite() {
            return Err(ModelError::NotFinite { cable, field });
        }
    }
    if c.f_min < 0.0 {
        return Err(ModelError::NotPositive { cable, field: "f_min", value: c.f_min, unit: "N" });
    }
    if !(c.f_min < c.f_max) {
        return Err(ModelError::BoundsOrder {
            cable: i,
            lower: "f_min",
            lower_value: c.f_min,
            upper: "f_max",
            upper_value: c.f_max,
            unit: "N",
        });
    }
    if !(c.length_min > 0.0) {
        let value = c.length_min * 1e3;
        return Err(ModelError::NotPositive { cable, field: "length_min", value, unit: "mm" });
    }
    if !(c.length_min < c.length_max) {
        return Err(ModelError::BoundsOrder {
            cable: i,
            lower: "length_min",
            lower_value: c.length_min * 1e3,
            upper: "length_max",
            upper_value: c.length_max * 1e3,
            unit: "mm",
        });
    }
    if !(c.ea > 0.0) {
        return Err(ModelError::NotPositive { cable, field: "ea", value: c.ea, unit: "N" });
    }
    if let Some(p) = &c.pulley {
        if !p.radius.is_finite() || !p.frame.iter().all(|x| x.is_finite()) {
            return Err(ModelError::NotFinite { cable, field: "pulley" });
        }
        if !(p.radius > 0.0) {
            let value = p.radius * 1e3;
            return Err(ModelError::NotPositive { cable, field: "pulley.radius", value, unit: "mm" });
        }
        if !(p.axis().norm() > 0.5) {
            return Err(ModelError::PulleyAxis { cable: i });
        }
    }
    c.winch.validate(i, c.length_min, c.length_max)
}

/// True when all anchors lie on one line (within 1 um over the frame's size).
fn anchors_collinear<const M: usize>(cables: &[Cable; M]) -> bool {
    let a0 = cables[0].anchor;
    let Some(far) = cables.iter().map(|c| c.anchor - a0).max_by(|u, v| u.norm().total_cmp(&v.norm())) else {
        return true;
    };
    let size = far.norm();
    if size < 1e-9 {
        return true;
    }
    let dir = far / size;
    cables.iter().all(|c| {
        let d = c.anchor - a0;
        (d - dir * d.dot(&dir)).norm() < 1e-6 * size.max(1.0)
    })
}
