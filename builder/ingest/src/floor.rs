//! Putting every take on one floor.
//!
//! Mocap takes do not agree on where the floor is. In the CMU exp-map release the ankles of
//! a standing actor sit anywhere from -2 cm (`basketball_signal_5`) to 13 cm (`jumping_4`)
//! above y = 0, because each take's root height was stored against its own reference. A
//! graph that jumps between such takes drops or lifts the character by up to 15 cm, and a
//! foot-contact rule with one rest height per leg sees the feet of half the takes as
//! always planted and those of the other half as never planted.
//!
//! So each take is raised or lowered, as a whole, until its floor level is at
//! [`ANKLE_FLOOR_HEIGHT`]. The floor level is a low percentile of the *lower* ankle's
//! height over the take's frames: while standing, walking or running one foot is nearly
//! always on the ground, and the percentile passes over the few frames of a jump or a
//! tracking glitch. One constant shift per take keeps every motion as recorded, ramps and
//! stairs included; it only fixes where the take stands.

use super::canonical::{self, JOINTS};
use super::{IngestError, Motion};

/// Height (metres, Y up) every take's ankles are put at when standing: a typical ankle
/// joint height over the sole. The Bandai Namco takes stand at 0.117 m, CMU's BVH takes
/// at 0.08-0.10 m.
pub const ANKLE_FLOOR_HEIGHT: f32 = 0.10;

/// Fraction of frames whose lower ankle may lie below the floor level (jumps, glitches).
const FLOOR_PERCENTILE: f32 = 0.10;

/// The canonical ankles (`RightFoot`, `LeftFoot`).
fn ankles() -> [usize; 2] {
    let at = |name: &str| JOINTS.iter().position(|j| *j == name).unwrap_or(0);
    [at("RightFoot"), at("LeftFoot")]
}

/// A canonical take's floor level: the [`FLOOR_PERCENTILE`] of its lower ankle's height
/// over frames (`positions` frame-major, `joints` per frame; `None` without frames).
pub fn floor_level(positions: &[[f32; 3]], joints: usize) -> Option<f32> {
    let [r, l] = ankles();
    let mut low: Vec<f32> = positions
        .chunks_exact(joints.max(1))
        .filter_map(|p| Some(p.get(r)?[1].min(p.get(l)?[1])))
        .collect();
    if low.is_empty() {
        return None;
    }
    low.sort_by(|a, b| a.total_cmp(b));
    let i = ((low.len() - 1) as f32 * FLOOR_PERCENTILE) as usize;
    Some(low[i])
}

/// Moves a motion up by `dy` metres: its positions and, with rotations, its root
/// translation (rotations are unchanged, so forward kinematics still gives the positions).
pub fn raise(m: &mut Motion, dy: f32) {
    for p in &mut m.positions {
        p[1] += dy;
    }
    for t in m.root_translation.iter_mut().flatten() {
        t[1] += dy;
    }
}

/// [`canonical::to_canonical`], with the source and its canonical copy both moved so the
/// take's floor level is at [`ANKLE_FLOOR_HEIGHT`].
pub fn to_canonical_on_floor(source: &mut Motion) -> Result<Motion, IngestError> {
    to_canonical_at(source, ANKLE_FLOOR_HEIGHT)
}

/// [`to_canonical_on_floor`] with the floor level at `height` (a blob's
/// `floor_height`).
pub fn to_canonical_at(source: &mut Motion, height: f32) -> Result<Motion, IngestError> {
    let mut c = canonical::to_canonical(source)?;
    if let Some(level) = floor_level(&c.positions, c.skeleton.len()) {
        let dy = height - level;
        raise(&mut c, dy);
        raise(source, dy);
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Family, Skeleton};
    use std::path::PathBuf;

    /// A canonical take of `frames` frames: every joint at height `y(f, joint)`.
    fn take(frames: usize, y: impl Fn(usize, usize) -> f32) -> Motion {
        let j = JOINTS.len();
        Motion {
            source: PathBuf::from("t"),
            fps: 30.0,
            skeleton: Skeleton {
                names: JOINTS.iter().map(|s| s.to_string()).collect(),
                parents: vec![None; j],
                offsets: vec![[0.0; 3]; j],
            },
            family: Family::Canonical,
            positions: (0..frames * j)
                .map(|i| [0.0, y(i / j, i % j), 0.0])
                .collect(),
            rotations: None,
            root_translation: Some(vec![[0.0, 1.0, 0.0]; frames]),
            bvh: None,
            joint_map: None,
        }
    }

    #[test]
    fn the_floor_is_the_lower_ankle_and_jumps_do_not_move_it() {
        let [r, l] = ankles();
        // Walking in place at 0.3 m: one ankle on the floor, the other 10 cm up, in turn;
        // frames 40..45 of 100 are a jump with both ankles 50 cm up.
        let m = take(100, |f, q| {
            let base = if (40..45).contains(&f) { 0.8 } else { 0.3 };
            let up = if (q == r) == (f % 2 == 0) { 0.1 } else { 0.0 };
            if q == r || q == l {
                base + up
            } else {
                base + 0.7
            }
        });
        assert!((floor_level(&m.positions, JOINTS.len()).unwrap() - 0.3).abs() < 1e-6);
    }

    #[test]
    fn a_take_is_moved_to_the_floor_with_its_root_translation() {
        let [r, _] = ankles();
        let mut m = take(20, |_, q| if q == r { -0.05 } else { 0.5 });
        let c = to_canonical_on_floor(&mut m).unwrap();
        assert!(
            (floor_level(&c.positions, JOINTS.len()).unwrap() - ANKLE_FLOOR_HEIGHT).abs() < 1e-6
        );
        let dy = ANKLE_FLOOR_HEIGHT + 0.05;
        assert!((m.positions[r][1] - ANKLE_FLOOR_HEIGHT).abs() < 1e-6);
        assert!((m.positions[0][1] - (0.5 + dy)).abs() < 1e-6);
        assert!((m.root_translation.as_ref().unwrap()[7][1] - (1.0 + dy)).abs() < 1e-6);
        assert_eq!(
            floor_level(&take(0, |_, _| 0.0).positions, JOINTS.len()),
            None
        );
    }
}
