//! The robot types the project runs, stated once: every motion pattern with 2 to 8 cables where it can
//! hold its platform, a robot of any of them read from a file, and the dispatch to generic code.
//!
//! The core's algorithms are generic over the pattern and the cable count (const generics, no
//! allocation); a file names them at run time. [`AnyRobot`] holds one of the supported types and
//! [`with_any_robot!`] runs generic code on whichever it holds, so that the CLI and the Python
//! bindings dispatch from this one place. Adding a type is one variant, one arm in the macro and one
//! line in [`AnyRobot::build`]; the test below holds the three lists and [`SUPPORTED`] equal.
use crate::description::{
    CableDescription, Description, DescriptionError, FrameDescription, InertiaDescription, PlatformDescription,
};
use crate::{MotionPattern, PlanarPoint, PlanarPose, Robot, SpatialPoint, SpatialPose};

/// The most cables a supported robot has.
pub const MAX_CABLES: usize = 8;

/// The motion patterns, with their degrees of freedom.
pub const PATTERNS: [(&str, usize); 4] = [
    (<PlanarPoint as MotionPattern<2>>::NAME, 2),
    (<PlanarPose as MotionPattern<3>>::NAME, 3),
    (<SpatialPoint as MotionPattern<3>>::NAME, 3),
    (<SpatialPose as MotionPattern<6>>::NAME, 6),
];

/// A supported robot type: pattern and cable count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RobotType {
    /// Motion pattern name, as in robot files.
    pub pattern: &'static str,
    /// Its degrees of freedom n.
    pub dof: usize,
    /// Cables m.
    pub cables: usize,
}

impl RobotType {
    /// True when the type needs gravity to hold its platform (m = n: a suspended robot).
    pub fn needs_gravity(&self) -> bool {
        self.cables == self.dof
    }
}

/// Every supported type, pattern by pattern: from n cables (held by gravity) to [`MAX_CABLES`].
pub const SUPPORTED: [RobotType; 22] = {
    let mut out = [RobotType { pattern: "", dof: 0, cables: 0 }; 22];
    let (mut k, mut p) = (0, 0);
    while p < PATTERNS.len() {
        let (pattern, dof) = PATTERNS[p];
        let mut m = dof;
        while m <= MAX_CABLES {
            out[k] = RobotType { pattern, dof, cables: m };
            k += 1;
            m += 1;
        }
        p += 1;
    }
    out
};

/// The supported set in words, for messages and `--help`.
pub fn supported_text() -> String {
    let parts: Vec<String> = PATTERNS.iter().map(|(p, n)| format!("{p} with {n} to {MAX_CABLES} cables")).collect();
    format!("{} (n cables, n the degrees of freedom, only where gravity holds the platform)", parts.join(", "))
}

/// Why a file's robot is not one the project runs.
pub fn check_type(pattern: &str, cables: usize, gravity: bool) -> Result<RobotType, String> {
    let Some(&(name, dof)) = PATTERNS.iter().find(|(p, _)| *p == pattern) else {
        let names: Vec<&str> = PATTERNS.iter().map(|(p, _)| *p).collect();
        return Err(format!("unknown motion pattern `{pattern}`: one of {}", names.join(", ")));
    };
    if cables > MAX_CABLES || cables < dof {
        return Err(format!(
            "{pattern} with {cables} cables is not supported: {name} runs with {dof} to {MAX_CABLES} cables"
        ));
    }
    if cables == dof && !gravity {
        return Err(format!(
            "{cables} cables cannot hold a {pattern} platform ({dof} degrees of freedom) without gravity: \
             give [platform] gravity_m_s2 if its weight pulls against the cables (a suspended robot), or use \
             at least {} cables",
            dof + 1
        ));
    }
    Ok(RobotType { pattern: name, dof, cables })
}

/// A robot of any supported type.
#[derive(Debug, Clone, PartialEq)]
#[allow(missing_docs, reason = "the variants are named by pattern and cable count")]
pub enum AnyRobot {
    PlanarPoint2(Robot<PlanarPoint, 2, 2>),
    PlanarPoint3(Robot<PlanarPoint, 2, 3>),
    PlanarPoint4(Robot<PlanarPoint, 2, 4>),
    PlanarPoint5(Robot<PlanarPoint, 2, 5>),
    PlanarPoint6(Robot<PlanarPoint, 2, 6>),
    PlanarPoint7(Robot<PlanarPoint, 2, 7>),
    PlanarPoint8(Robot<PlanarPoint, 2, 8>),
    PlanarPose3(Robot<PlanarPose, 3, 3>),
    PlanarPose4(Robot<PlanarPose, 3, 4>),
    PlanarPose5(Robot<PlanarPose, 3, 5>),
    PlanarPose6(Robot<PlanarPose, 3, 6>),
    PlanarPose7(Robot<PlanarPose, 3, 7>),
    PlanarPose8(Robot<PlanarPose, 3, 8>),
    SpatialPoint3(Robot<SpatialPoint, 3, 3>),
    SpatialPoint4(Robot<SpatialPoint, 3, 4>),
    SpatialPoint5(Robot<SpatialPoint, 3, 5>),
    SpatialPoint6(Robot<SpatialPoint, 3, 6>),
    SpatialPoint7(Robot<SpatialPoint, 3, 7>),
    SpatialPoint8(Robot<SpatialPoint, 3, 8>),
    SpatialPose6(Robot<SpatialPose, 6, 6>),
    SpatialPose7(Robot<SpatialPose, 6, 7>),
    SpatialPose8(Robot<SpatialPose, 6, 8>),
}

/// Runs `$body` with `$r` bound to the concrete `Robot<P, N, M>` inside `$any` (an `AnyRobot` or a
/// reference to one): the generic code is compiled once per supported type.
#[macro_export]
macro_rules! with_any_robot {
    ($any:expr, $r:ident => $body:expr) => {{
        use $crate::any_robot::AnyRobot as A;
        match $any {
            A::PlanarPoint2($r) => $body,
            A::PlanarPoint3($r) => $body,
            A::PlanarPoint4($r) => $body,
            A::PlanarPoint5($r) => $body,
            A::PlanarPoint6($r) => $body,
            A::PlanarPoint7($r) => $body,
            A::PlanarPoint8($r) => $body,
            A::PlanarPose3($r) => $body,
            A::PlanarPose4($r) => $body,
            A::PlanarPose5($r) => $body,
            A::PlanarPose6($r) => $body,
            A::PlanarPose7($r) => $body,
            A::PlanarPose8($r) => $body,
            A::SpatialPoint3($r) => $body,
            A::SpatialPoint4($r) => $body,
            A::SpatialPoint5($r) => $body,
            A::SpatialPoint6($r) => $body,
            A::SpatialPoint7($r) => $body,
            A::SpatialPoint8($r) => $body,
            A::SpatialPose6($r) => $body,
            A::SpatialPose7($r) => $body,
            A::SpatialPose8($r) => $body,
        }
    }};
}

impl AnyRobot {
    /// Builds the robot a description describes: its type checked against [`SUPPORTED`] (a refusal
    /// says why), then validated as [`Description::build`] does.
    pub fn build(desc: &Description) -> Result<Self, DescriptionError> {
        let gravity =
            desc.platform.as_ref().and_then(|p| p.gravity_m_s2.as_ref()).is_some_and(|g| g.iter().any(|x| *x != 0.0));
        let t = check_type(&desc.pattern, desc.cables.len(), gravity).map_err(|message| DescriptionError::Invalid {
            path: None,
            key: "pattern",
            message,
        })?;
        Ok(match (t.pattern, t.cables) {
            ("planar-point", 2) => AnyRobot::PlanarPoint2(desc.build()?),
            ("planar-point", 3) => AnyRobot::PlanarPoint3(desc.build()?),
            ("planar-point", 4) => AnyRobot::PlanarPoint4(desc.build()?),
            ("planar-point", 5) => AnyRobot::PlanarPoint5(desc.build()?),
            ("planar-point", 6) => AnyRobot::PlanarPoint6(desc.build()?),
            ("planar-point", 7) => AnyRobot::PlanarPoint7(desc.build()?),
            ("planar-point", 8) => AnyRobot::PlanarPoint8(desc.build()?),
            ("planar-pose", 3) => AnyRobot::PlanarPose3(desc.build()?),
            ("planar-pose", 4) => AnyRobot::PlanarPose4(desc.build()?),
            ("planar-pose", 5) => AnyRobot::PlanarPose5(desc.build()?),
            ("planar-pose", 6) => AnyRobot::PlanarPose6(desc.build()?),
            ("planar-pose", 7) => AnyRobot::PlanarPose7(desc.build()?),
            ("planar-pose", 8) => AnyRobot::PlanarPose8(desc.build()?),
            ("spatial-point", 3) => AnyRobot::SpatialPoint3(desc.build()?),
            ("spatial-point", 4) => AnyRobot::SpatialPoint4(desc.build()?),
            ("spatial-point", 5) => AnyRobot::SpatialPoint5(desc.build()?),
            ("spatial-point", 6) => AnyRobot::SpatialPoint6(desc.build()?),
            ("spatial-point", 7) => AnyRobot::SpatialPoint7(desc.build()?),
            ("spatial-point", 8) => AnyRobot::SpatialPoint8(desc.build()?),
            ("spatial-pose", 6) => AnyRobot::SpatialPose6(desc.build()?),
            ("spatial-pose", 7) => AnyRobot::SpatialPose7(desc.build()?),
            ("spatial-pose", 8) => AnyRobot::SpatialPose8(desc.build()?),
            (pattern, m) => {
                // check_type admits only what SUPPORTED lists, and the test holds every entry to an arm.
                let message = format!("{pattern} with {m} cables has no robot type compiled in");
                return Err(DescriptionError::Invalid { path: None, key: "pattern", message });
            }
        })
    }

    /// Reads a file and builds its robot; every error names the file.
    pub fn load(path: &std::path::Path) -> Result<(Description, Self), DescriptionError> {
        let d = Description::from_path(path)?;
        let robot = Self::build(&d).map_err(|e| e.with_path(&path.display().to_string()))?;
        Ok((d, robot))
    }

    /// Its type.
    pub fn robot_type(&self) -> RobotType {
        fn of<P: MotionPattern<N>, const N: usize, const M: usize>(_: &Robot<P, N, M>) -> RobotType {
            RobotType { pattern: P::NAME, dof: N, cables: M }
        }
        with_any_robot!(self, r => of(r))
    }

    /// The description of this robot (as [`Description::of`]).
    pub fn describe(&self, name: &str) -> Description {
        with_any_robot!(self, r => Description::of(r, name))
    }
}

impl From<crate::SeedRobot> for AnyRobot {
    fn from(r: crate::SeedRobot) -> Self {
        AnyRobot::PlanarPose4(r)
    }
}

/// A starting robot file for a supported type (`cdpr-cli config --pattern P --cables M`): the seed's
/// winches and limits, anchors spread around a frame of about the seed's size, attachments facing them,
/// and where the type needs gravity a suspended layout (anchors above, gravity down, a frame box).
pub fn template(t: RobotType) -> Description {
    use core::f64::consts::PI;
    let mut d = Description::of(&crate::seed::robot(), &format!("{}-{}", t.pattern, t.cables));
    d.pattern = t.pattern.to_string();
    let m = t.cables;
    let planar = t.pattern.starts_with("planar");
    let turns = t.pattern.ends_with("pose");
    let suspended = t.needs_gravity();
    // Anchors within 0.6 m of the centre (and 1 m high) keep every length inside the seed winch's
    // 250..1850 mm over the middle of the frame.
    let (r_anchor, r_attach) = (0.6, 0.05);
    let cable = |anchor: Vec<f64>, attachment: Vec<f64>| CableDescription {
        anchor_mm: Some(anchor),
        attachment_mm: Some(attachment),
        ..CableDescription::default()
    };
    let at = |k: usize, r: f64| {
        let a = 2.0 * PI * k as f64 / m as f64 + PI / m as f64;
        (r * a.cos() * 1e3, r * a.sin() * 1e3)
    };
    let round = |v: f64| (v * 1e3).round() / 1e3;
    d.cables = (0..m)
        .map(|k| {
            let (ax, ay) = at(k, r_anchor);
            let (bx, by) = if turns { at(k, r_attach) } else { (0.0, 0.0) };
            match (planar, suspended) {
                // A wall: the anchors along the top edge, from -0.6 to 0.6 m.
                (true, true) => {
                    let x = if m == 1 { 0.0 } else { -600.0 + 1200.0 * k as f64 / (m - 1) as f64 };
                    let bx = if turns { -50.0 + 100.0 * k as f64 / (m - 1) as f64 } else { 0.0 };
                    cable(vec![round(x), 0.0], vec![round(bx), 0.0])
                }
                (true, false) => cable(vec![round(ax), round(ay)], vec![round(bx), round(by)]),
                // Suspended in space: every anchor on the ceiling, 1 m up.
                (false, true) => cable(vec![round(ax), round(ay), 1000.0], vec![round(bx), round(by), 0.0]),
                // Fully constrained in space: anchors alternately at the floor and the ceiling, the
                // attachments (of a body) at the matching corners of a 0.1 m box: crossing cables.
                (false, false) => {
                    let z = if k % 2 == 0 { 0.0 } else { 1000.0 };
                    let bz = if turns { if k % 2 == 0 { -50.0 } else { 50.0 } } else { 0.0 };
                    cable(vec![round(ax), round(ay), z], vec![round(bx), round(by), bz])
                }
            }
        })
        .collect();
    let gravity = match (planar, suspended) {
        (_, false) => None,
        (true, true) => Some(vec![0.0, -9.81]),
        (false, true) => Some(vec![0.0, 0.0, -9.81]),
    };
    let inertia = match (turns, planar) {
        (false, _) => None,
        (true, true) => Some(InertiaDescription::Scalar(2e-4)),
        (true, false) => Some(InertiaDescription::Principal([4e-4, 4e-4, 4e-4])),
    };
    d.platform = Some(PlatformDescription {
        mass_kg: 0.25,
        inertia_kg_m2: inertia,
        center_of_mass_mm: None,
        gravity_m_s2: gravity,
    });
    d.frame = match (planar, suspended) {
        (_, false) => None,
        (true, true) => Some(FrameDescription { min_mm: vec![-600.0, -900.0], max_mm: vec![600.0, 0.0] }),
        (false, true) => {
            Some(FrameDescription { min_mm: vec![-600.0, -600.0, 0.0], max_mm: vec![600.0, 600.0, 1000.0] })
        }
    };
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_supported_type_has_a_variant_and_a_template_that_builds() {
        for t in SUPPORTED {
            let d = template(t);
            let robot = AnyRobot::build(&d).unwrap_or_else(|e| panic!("{t:?}: {e}"));
            assert_eq!(robot.robot_type(), t);
            // What a template writes reads back the same robot (the TOML round trip).
            let back = AnyRobot::build(&Description::from_toml(&d.to_toml()).unwrap()).unwrap();
            assert_eq!(back, robot, "{t:?}");
        }
        // The table spans each pattern from n to MAX_CABLES cables, nothing else.
        let expected: usize = PATTERNS.iter().map(|(_, n)| MAX_CABLES + 1 - n).sum();
        assert_eq!(SUPPORTED.len(), expected);
    }

    #[test]
    fn files_outside_the_set_are_refused_with_the_reason() {
        let mut d = template(RobotType { pattern: "planar-point", dof: 2, cables: 3 });
        d.cables.truncate(2);
        let e = AnyRobot::build(&d).unwrap_err().to_string();
        assert!(e.contains("2 cables cannot hold a planar-point platform") && e.contains("gravity_m_s2"), "{e}");
        let mut nine = template(RobotType { pattern: "spatial-point", dof: 3, cables: 8 });
        nine.cables.push(nine.cables[0].clone());
        let e = AnyRobot::build(&nine).unwrap_err().to_string();
        assert!(e.contains("spatial-point with 9 cables is not supported") && e.contains("3 to 8"), "{e}");
        let mut odd = template(RobotType { pattern: "planar-pose", dof: 3, cables: 4 });
        odd.pattern = "planar-posture".into();
        let e = AnyRobot::build(&odd).unwrap_err().to_string();
        assert!(e.contains("unknown motion pattern `planar-posture`"), "{e}");
    }

    #[test]
    fn a_wall_plotter_needs_its_frame_box_and_its_weight() {
        let t = RobotType { pattern: "planar-point", dof: 2, cables: 2 };
        let mut d = template(t);
        d.frame = None;
        let e = AnyRobot::build(&d).unwrap_err().to_string();
        assert!(e.contains("collinear"), "{e}");
        let mut d = template(t);
        d.platform.as_mut().unwrap().gravity_m_s2 = Some(vec![0.0, 0.0, -9.81]);
        let e = AnyRobot::build(&d).unwrap_err().to_string();
        assert!(e.contains("platform.gravity_m_s2: has 3 values; a planar-point robot takes 2 (x, y)"), "{e}");
        let mut d = template(t);
        d.platform.as_mut().unwrap().inertia_kg_m2 = Some(InertiaDescription::Scalar(1e-3));
        let e = AnyRobot::build(&d).unwrap_err().to_string();
        assert!(e.contains("a planar-point platform does not turn"), "{e}");
    }

    #[test]
    fn a_spatial_inertia_must_be_a_body_s() {
        let t = RobotType { pattern: "spatial-pose", dof: 6, cables: 8 };
        let mut d = template(t);
        let mut with = |inertia| {
            d.platform.as_mut().unwrap().inertia_kg_m2 = Some(inertia);
            d.clone()
        };
        let asymmetric = with(InertiaDescription::Full([[1e-3, 2e-3, 0.0], [0.0, 1e-3, 0.0], [0.0, 0.0, 1e-3]]));
        let e = AnyRobot::build(&asymmetric).unwrap_err().to_string();
        assert!(e.contains("symmetric and positive definite"), "{e}");
        let e = AnyRobot::build(&with(InertiaDescription::Scalar(1e-3))).unwrap_err().to_string();
        assert!(e.contains("not one number"), "{e}");
        let d = with(InertiaDescription::Full([[1e-3, 1e-4, 0.0], [1e-4, 1e-3, 0.0], [0.0, 0.0, 1e-3]]));
        let platform = d.platform_model::<SpatialPose, 6>().unwrap().unwrap();
        assert_eq!(platform.inertia[(0, 1)], 1e-4);
    }
}
