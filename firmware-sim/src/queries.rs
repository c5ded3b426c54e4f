//! The fixed queries the firmware answers, and how their input poses are made.
//!
//! Query poses come from the embedded blob itself (the firmware has nothing else), moved to
//! another place and heading on the floor and shaken by up to ±1 cm per coordinate with a
//! fixed hash, so that no query is an exact database frame. Frames are given as
//! (take, offset into the take), wrapped into the take, so the queries stay valid on any
//! blob with enough takes.

use mograph_runtime::pose::Yaw;
use mograph_runtime::Blob;

/// A database frame named by take and offset (both taken modulo what the blob has).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct At {
    /// Take index (modulo the blob's take count).
    pub take: u32,
    /// Frame offset into the take (modulo its length).
    pub offset: u32,
}

/// A pose-search query: one pose, [`crate::config::SEARCH_K`] matches, exact and hashed.
#[derive(Clone, Copy, Debug)]
pub struct SearchQuery {
    /// Where the pose comes from.
    pub at: At,
}

/// A completion query.
#[derive(Clone, Copy, Debug)]
pub struct CompleteQuery {
    /// Start pose.
    pub start: At,
    /// End pose.
    pub end: At,
    /// Requested length in frames (at most [`crate::config::MAX_COMPLETE_FRAMES`]).
    pub frames: u32,
}

/// A prediction query.
#[derive(Clone, Copy, Debug)]
pub struct PredictQuery {
    /// The last observed frame; [`crate::config::HISTORY`] frames end on it.
    pub last: At,
    /// Frames wanted (at most [`crate::config::MAX_HORIZON`]).
    pub horizon: u32,
}

/// The pose-search queries.
pub const SEARCHES: [SearchQuery; 3] = [
    SearchQuery {
        at: At {
            take: 0,
            offset: 200,
        },
    },
    SearchQuery {
        at: At {
            take: 7,
            offset: 333,
        },
    },
    SearchQuery {
        at: At {
            take: 19,
            offset: 50,
        },
    },
];

/// The completion queries: start and end in different takes, so that paths jump.
pub const COMPLETIONS: [CompleteQuery; 3] = [
    CompleteQuery {
        start: At {
            take: 5,
            offset: 300,
        },
        end: At {
            take: 6,
            offset: 400,
        },
        frames: 120,
    },
    CompleteQuery {
        start: At {
            take: 13,
            offset: 300,
        },
        end: At {
            take: 14,
            offset: 400,
        },
        frames: 120,
    },
    CompleteQuery {
        start: At {
            take: 8,
            offset: 60,
        },
        end: At {
            take: 9,
            offset: 160,
        },
        frames: 120,
    },
];

/// The prediction queries.
pub const PREDICTIONS: [PredictQuery; 2] = [
    PredictQuery {
        last: At {
            take: 5,
            offset: 400,
        },
        horizon: 60,
    },
    PredictQuery {
        last: At {
            take: 14,
            offset: 90,
        },
        horizon: 60,
    },
];

/// The global frame `at` names on `blob` (`None` for a blob without takes).
pub fn frame(blob: &Blob, at: At) -> Option<u32> {
    let n = blob.sequence_count() as u32;
    if n == 0 {
        return None;
    }
    let s = blob.sequence((at.take % n) as usize)?;
    Some(s.first_frame + at.offset % s.frames.max(1))
}

/// A small fixed hash (splitmix-style) for the pose noise.
fn hash(a: u32, b: u32) -> u32 {
    let mut x = (a as u64) << 32 | b as u64;
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    (x ^ (x >> 31)) as u32
}

/// Writes the query pose made from database frame `f` into `out` (`blob.joints()` long):
/// turned by `0.7 + 0.1 * variant` rad, moved by (1.5, -2.0) m on the floor, each
/// coordinate shaken by a fixed amount in [-1, 1] cm. `variant` separates the poses of
/// different queries made from the same frame. Same operations, same bits on every target.
pub fn pose(blob: &Blob, f: u32, variant: u32, out: &mut [[f32; 3]]) -> Option<()> {
    blob.pose(f as usize, out)?;
    let yaw = Yaw::from_angle(0.7 + 0.1 * variant as f32);
    for (j, p) in out.iter_mut().take(blob.joints()).enumerate() {
        let r = yaw.apply(*p);
        let mut q = [r[0] + 1.5, r[1], r[2] - 2.0];
        for (c, v) in q.iter_mut().enumerate() {
            let h = hash(f ^ variant << 24, (j * 3 + c) as u32);
            *v += ((h % 2001) as f32 - 1000.0) * 1.0e-5;
        }
        *p = q;
    }
    Some(())
}

/// Writes the `HISTORY` frames ending at `last` (clamped at its take's start), oldest first,
/// frame-major, each made with [`pose`] and the same `variant`.
pub fn history(blob: &Blob, last: u32, variant: u32, out: &mut [[f32; 3]]) -> Option<()> {
    let j = blob.joints();
    let seq = blob.sequence_of_frame(last)?;
    let n = out.len().checked_div(j)?;
    for k in 0..n {
        let back = (n - 1 - k) as u32;
        let f = last.saturating_sub(back).max(seq.first_frame);
        pose(blob, f, variant, out.get_mut(k * j..(k + 1) * j)?)?;
    }
    Some(())
}
