//! The channels of a run's log and of its live view, in one place: topic, schema name and JSON Schema,
//! referred to by their index here (what the log writer, the live view and the report share).

/// The channels of the log and of the live view, in one place: topic, schema name, JSON Schema. The
/// writer refers to them by their index here ([`LENGTHS`], ...).
pub const CHANNELS: [(&str, &str, &str); 12] = [
    ("/cdpr/cables/length", "cdpr.CableLengths", schemas::CABLE_LENGTHS),
    ("/cdpr/cables/tension", "cdpr.CableTensions", schemas::CABLE_TENSIONS),
    ("/cdpr/pose/set", "foxglove.PoseInFrame", schemas::POSE_IN_FRAME),
    ("/cdpr/pose/estimated", "foxglove.PoseInFrame", schemas::POSE_IN_FRAME),
    ("/cdpr/pose/true", "foxglove.PoseInFrame", schemas::POSE_IN_FRAME),
    ("/cdpr/timing", "cdpr.LoopTiming", schemas::LOOP_TIMING),
    ("/cdpr/flags", "cdpr.CycleFlags", schemas::CYCLE_FLAGS),
    ("/cdpr/servo/status", "cdpr.ServoStatus", schemas::SERVO_STATUS),
    ("/cdpr/scene", "foxglove.SceneUpdate", schemas::SCENE_UPDATE),
    ("/cdpr/events", "foxglove.Log", schemas::LOG),
    ("/cdpr/pose/error", "cdpr.PoseError", schemas::POSE_ERROR),
    ("/cdpr/outcome", "cdpr.Outcome", schemas::OUTCOME),
];
pub const LENGTHS: usize = 0;
pub const TENSIONS: usize = 1;
pub const POSE_SET: usize = 2;
pub const POSE_EST: usize = 3;
pub const POSE_TRUE: usize = 4;
pub const TIMING: usize = 5;
pub const FLAGS: usize = 6;
pub const SERVO: usize = 7;
pub const SCENE: usize = 8;
pub const EVENTS: usize = 9;
pub const POSE_ERROR: usize = 10;
pub const OUTCOME: usize = 11;
/// JSON Schemas of the channels (Foxglove's for `foxglove.*`, abridged to the fields we write).
mod schemas {
    pub const CABLE_LENGTHS: &str = r#"{"title":"cdpr.CableLengths","description":"Commanded and measured cable lengths (m) and winch steps, cables 1-4","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"cycle":{"type":"integer"},"phase":{"type":"string"},"commanded":{"type":"array","items":{"type":"number"}},"measured":{"type":"array","items":{"type":"number"}},"commanded_steps":{"type":"array","items":{"type":"integer"}},"measured_steps":{"type":"array","items":{"type":"integer"}}}}"#;
    pub const CABLE_TENSIONS: &str = r#"{"title":"cdpr.CableTensions","description":"Desired (planned), estimated and (simulated plant only) true cable tensions (N), cables 1-4; null when not known; the cables' limits f_min and f_max (N)","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"cycle":{"type":"integer"},"desired":{"type":["array","null"],"items":{"type":"number"}},"estimated":{"type":["array","null"],"items":{"type":"number"}},"true":{"type":["array","null"],"items":{"type":"number"}},"f_min":{"type":"array","items":{"type":"number"}},"f_max":{"type":"array","items":{"type":"number"}}}}"#;
    pub const POSE_ERROR: &str = r#"{"title":"cdpr.PoseError","description":"Pose errors of the cycle against its set pose: estimate (FK on the encoders) minus set, and (simulated plant only) true minus set, [dx, dy, dphi] in m, m, rad; tracking: the cycle's own tracking error (m), the one its supervisor judges","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"cycle":{"type":"integer"},"estimate":{"type":"array","items":{"type":"number"}},"true":{"type":["array","null"],"items":{"type":"number"}},"tracking":{"type":"number"}}}"#;
    pub const CYCLE_FLAGS: &str = r#"{"title":"cdpr.CycleFlags","description":"Flags of the control cycle: per-cable bit masks (bit i = cable i+1) of slack, over-tension (estimate above f_max), servo alarm, goal not held and saturated force-loop correction; whole-robot booleans for a saturated position-loop correction, infeasible planned tensions, tracking error above the limit and a lost pose estimate","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"cycle":{"type":"integer"},"slack":{"type":"integer"},"over_tension":{"type":"integer"},"alarm":{"type":"integer"},"goal_mismatch":{"type":"integer"},"saturated":{"type":"integer"},"pose_saturated":{"type":"boolean"},"infeasible":{"type":"boolean"},"tracking":{"type":"boolean"},"estimate_lost":{"type":"boolean"}}}"#;
    pub const OUTCOME: &str = r#"{"title":"cdpr.Outcome","description":"How the run ended, written once at its end: outcome (completed, interrupted, safety_stop, bus_lost, link_lost, underrun), the interrupt (request, terminate, release), the stop reason's kind and cable (1-based), the message, and the loop time (s)","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"outcome":{"type":"string"},"interrupt":{"type":["string","null"]},"reason":{"type":["string","null"]},"cable":{"type":["integer","null"]},"message":{"type":["string","null"]},"t":{"type":"number"}}}"#;
    pub const LOOP_TIMING: &str = r#"{"title":"cdpr.LoopTiming","description":"Control-loop timing, s","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"cycle":{"type":"integer"},"t":{"type":"number"},"period":{"type":"number"},"jitter":{"type":"number"},"bus_time":{"type":"number"},"compute_time":{"type":"number"}}}"#;
    pub const SERVO_STATUS: &str = r#"{"title":"cdpr.ServoStatus","description":"Feedback of servos 1-4: position (steps), speed (steps/s), load (0.1 % duty), current (6.5 mA counts), voltage (V), temperature (degC), status (alarm bits of register 65)","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"cycle":{"type":"integer"},"servos":{"type":"array","items":{"type":"object","properties":{"id":{"type":"integer"},"position":{"type":"integer"},"speed":{"type":"integer"},"load":{"type":"integer"},"current":{"type":"integer"},"voltage":{"type":"number"},"temperature":{"type":"integer"},"status":{"type":"integer"}}}}}}"#;
    const TIME: &str = r#"{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}}"#;
    const VEC3: &str =
        r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}"#;
    const QUAT: &str = r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}"#;
    const COLOR: &str = r#"{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}}"#;
    macro_rules! pose {
        () => {
            concat!(r#"{"type":"object","properties":{"position":"#, r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}"#, r#","orientation":"#, r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}"#, "}}")
        };
    }
    pub const POSE_IN_FRAME: &str = concat!(
        r#"{"title":"foxglove.PoseInFrame","description":"A timestamped pose for an object or reference frame in 3D space","type":"object","properties":{"timestamp":"#,
        r#"{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}}"#,
        r#","frame_id":{"type":"string"},"pose":"#,
        pose!(),
        "}}"
    );
    pub const LOG: &str = r#"{"title":"foxglove.Log","description":"A log message","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}},"level":{"type":"integer","enum":[0,1,2,3,4,5]},"message":{"type":"string"},"name":{"type":"string"},"file":{"type":"string"},"line":{"type":"integer","minimum":0}}}"#;
    pub const SCENE_UPDATE: &str = concat!(
        r#"{"title":"foxglove.SceneUpdate","description":"An update to the entities displayed in a 3D scene","type":"object","properties":{"deletions":{"type":"array","items":{"type":"object"}},"entities":{"type":"array","items":{"type":"object","properties":{"timestamp":"#,
        r#"{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}}"#,
        r#","frame_id":{"type":"string"},"id":{"type":"string"},"lifetime":"#,
        r#"{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}}"#,
        r#","frame_locked":{"type":"boolean"},"metadata":{"type":"array"},"arrows":{"type":"array"},"spheres":{"type":"array"},"cylinders":{"type":"array"},"triangles":{"type":"array"},"texts":{"type":"array"},"models":{"type":"array"},"cubes":{"type":"array","items":{"type":"object","properties":{"pose":"#,
        pose!(),
        r#","size":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},"color":{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}}}}},"lines":{"type":"array","items":{"type":"object","properties":{"type":{"type":"integer","enum":[0,1,2]},"pose":"#,
        pose!(),
        r#","thickness":{"type":"number"},"scale_invariant":{"type":"boolean"},"points":{"type":"array","items":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}},"color":{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}},"colors":{"type":"array"},"indices":{"type":"array","items":{"type":"integer"}}}}}}}}}}"#
    );
    #[allow(dead_code)]
    const _UNUSED: [&str; 4] = [TIME, VEC3, QUAT, COLOR];

    #[cfg(test)]
    mod tests {
        /// Every series of the Foxglove layout in docs/ names a channel of the log and a field of its
        /// schema (a renamed field would leave an empty plot in the user's Foxglove).
        #[test]
        fn the_foxglove_layout_plots_fields_that_the_channels_have() {
            let layout: serde_json::Value =
                serde_json::from_str(include_str!("../../../docs/foxglove-layout.json")).expect("layout is JSON");
            let mut n = 0;
            for (id, panel) in layout["configById"].as_object().unwrap() {
                for path in panel["paths"].as_array().into_iter().flatten() {
                    let v = path["value"].as_str().unwrap();
                    let (topic, field) = v.split_once('.').unwrap();
                    let field = field.split('[').next().unwrap();
                    let (_, _, schema) = super::super::CHANNELS
                        .iter()
                        .find(|c| c.0 == topic)
                        .unwrap_or_else(|| panic!("{id}: no channel {topic}"));
                    let s: serde_json::Value = serde_json::from_str(schema).unwrap();
                    assert!(s["properties"][field].is_object(), "{id}: {topic} has no field {field}");
                    n += 1;
                }
            }
            assert!(n >= 15, "{n} series");
            let scene = &layout["configById"]["3D!cdprscene"]["topics"]["/cdpr/scene"]["visible"];
            assert_eq!(scene, true);
        }

        #[test]
        fn schemas_are_json() {
            for s in [
                super::CABLE_LENGTHS,
                super::CABLE_TENSIONS,
                super::POSE_ERROR,
                super::OUTCOME,
                super::LOOP_TIMING,
                super::SERVO_STATUS,
                super::POSE_IN_FRAME,
                super::LOG,
                super::SCENE_UPDATE,
            ] {
                serde_json::from_str::<serde_json::Value>(s).unwrap_or_else(|e| panic!("{e}: {s}"));
            }
        }
    }
}
