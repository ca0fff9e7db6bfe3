//! Servo ID lists on the command line (`--ids 1-4,7`), shared by `scan` and `setup`.

use cdpr_servo::ServoId;

use crate::exit;

/// Parses `A-B` or `a,b,c` into IDs 0-253.
pub fn parse_ids(s: &str) -> anyhow::Result<Vec<ServoId>> {
    let bad = || exit::coded(exit::USAGE, format!("--ids: expected A-B or a,b,c with IDs 0-253, found `{s}`"));
    let mut out = Vec::new();
    for part in s.split(',') {
        let part = part.trim();
        let (a, b) = match part.split_once('-') {
            Some((a, b)) => (a.trim().parse::<u8>().map_err(|_| bad())?, b.trim().parse::<u8>().map_err(|_| bad())?),
            None => {
                let v = part.parse::<u8>().map_err(|_| bad())?;
                (v, v)
            }
        };
        if a > b || b > ServoId::MAX_UNICAST {
            return Err(bad());
        }
        out.extend((a..=b).filter_map(ServoId::unicast));
    }
    Ok(out)
}
