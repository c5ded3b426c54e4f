//! Foot-contact clean-up: lock planted feet in place and fix the legs by two-bone IK.
//!
//! Runs last in the position restore, on the finished frames, one leg at a time (the legs
//! come from the blob's `leg_chains` section; a blob without it locks nothing):
//!
//! 1. **Contacts.** A frame's foot is *down* when its ankle is less than
//!    [`contact_height`](super::RestoreOptions::contact_height) above the leg's rest height,
//!    and *planted* when it is down and its horizontal speed (central difference) is below
//!    [`contact_speed`](super::RestoreOptions::contact_speed). A run of planted frames is a
//!    contact's core; the contact grows from it over the neighbouring down frames while the
//!    ankle stays within [`lock_radius`](super::RestoreOptions::lock_radius) of the core's
//!    mean position: a foot that touches down and comes to rest is held from touch-down to
//!    lift-off, including the frames in which it still slides in or rolls off (the clip is
//!    known in full, so this is found offline), and a foot that shuffles on along the floor
//!    is held step by step. Contacts keep at least half a blend of frames between them.
//! 2. **Lock position.** The ankle keeps one horizontal position for the whole contact: the
//!    mean of its core; a contact that holds the first (last) frame keeps the first (last)
//!    frame's position instead, so the exact start and end poses stay exact (it may be up
//!    to twice the radius from the animated foot: the exact pose's stance is kept until
//!    the foot lifts), and a contact that stops less than a blend short of the first
//!    (last) frame, the foot down all the way, is held to it rather than blending off in
//!    the frames left. Its height stays as animated. A core that itself slides farther than the radius (a deliberate
//!    slide, a pivot) is left alone, as engines unlock a foot that strays.
//! 3. **Blend.** Over [`lock_blend`](super::RestoreOptions::lock_blend) frames before and
//!    after each contact the ankle goes from its animated path to the lock position with a
//!    smoothstep weight (positions are mixed, so the ankle arrives at rest and leaves from
//!    rest, no velocity jump). Between contacts closer than two blends the ankle goes from
//!    one lock to the next by smoothstep plus the animated path's own bulge off its chord
//!    (windowed by 16 f²(1 - f)²): at rest on both locks, the swing's shape kept in between. The
//!    first and last frames are untouched.
//! 4. **IK.** Hip fixed, the knee is solved analytically in the plane through the hip and
//!    the ankle target that holds the animated knee's bend direction (where the animated
//!    knee is nearly straight, that of the nearest earlier bent frame, so a straight knee
//!    pulled into a bend never folds backwards), both bone lengths kept exactly, and the
//!    knee turned at most [`KNEE_RATE`] faster than the animation turns it (where the lock
//!    would need more, at a touch-down the leg can only just reach or a lift-off held
//!    back, the ankle lags the lock for a few frames and catches up); a target out of
//!    reach gets the leg straightened towards it, and the last 2% of the reach is soft
//!    (the usual soft IK), so a leg pulled straight does not snap. Joints below the ankle
//!    (its descendants: toes, if any) move rigidly with it.
//!
//! The scratch (one `[f32; 3]` per frame) is the restore's retiming buffer, which is no
//! longer needed at this point, so foot locking adds nothing to
//! [`RestoreJob::arena_bytes`](super::RestoreJob::arena_bytes).
//!
//! The rotation restore ([`crate::rotations`]) runs the same lock on forward kinematics of
//! its rotations and turns the leg rotations to match (`rotations/feet.rs`).

use super::{at, segments::smoothstep};
use crate::blob::{Blob, LegChain, MAX_JOINTS};

/// Contact rule and blend, from [`RestoreOptions`](super::RestoreOptions).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LockParams {
    /// Metres above the rest height below which a foot is down.
    pub height: f32,
    /// Horizontal speed (m/s) below which a down foot is planted.
    pub speed: f32,
    /// Blend frames around each contact.
    pub blend: usize,
    /// Largest horizontal correction (metres) a contact may need to be locked.
    pub radius: f32,
    /// Frames per second of the frames.
    pub fps: f32,
    /// Fastest the IK may change a knee's bend against the animated bend, rad/s; where
    /// the lock would turn it faster (a touch-down whose lock the leg can only just reach,
    /// a lift-off held back), the ankle lags the lock for a few frames instead. Infinite
    /// turns the limit off (then the IK meets every target it can reach).
    pub knee_rate: f32,
}

/// Default of [`RestoreOptions::knee_rate`](super::RestoreOptions::knee_rate): fastest the
/// positions' lock may change a knee's bend against the animated bend, rad/s. Without a
/// limit the IK turned the knees up to three times as fast as the animation (99.9th
/// percentile of the knee angle's speed over 10 s validation completions on Bandai Namco:
/// 5.5 rad/s unlocked, 15.3 locked, 8.0 with this limit, which also skates less;
/// docs/foot-locking.md). The rotation lock caps it at its own, tighter limit
/// (`rotations::feet::KNEE_RATE`).
pub(crate) const KNEE_RATE: f32 = 2.0;

/// Bend of a knee (0 straight) whose bones `l1`, `l2` put hip and ankle `d` apart.
// Not f32::clamp: its min <= max assertion would pull float formatting into the no_std build.
#[allow(clippy::manual_clamp)]
fn bend_of(l1: f32, l2: f32, d: f32) -> f32 {
    let c = (l1 * l1 + l2 * l2 - d * d) / (2.0 * l1 * l2);
    core::f32::consts::PI - libm::acosf(c.max(-1.0).min(1.0))
}

/// Hip-ankle distance of a knee bent by `bend` (the inverse of [`bend_of`]).
fn reach_of(l1: f32, l2: f32, bend: f32) -> f32 {
    libm::sqrtf((l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * libm::cosf(bend)).max(0.0))
}

pub(crate) fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn add(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale(a: [f32; 3], s: f32) -> [f32; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}
pub(crate) fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: [f32; 3]) -> f32 {
    libm::sqrtf(dot(a, a))
}
fn finite(a: [f32; 3]) -> bool {
    a.iter().all(|v| v.is_finite())
}

/// Fraction of the leg's length over which the IK's reach goes soft before full extension.
const SOFT_REACH: f32 = 0.02;

/// Analytic two-bone IK: the hip stays, the knee and ankle move so that the ankle meets
/// `target` with both bone lengths (hip-knee, knee-ankle, as given) kept; the knee bends
/// towards the side the given knee bends to (its offset from the given hip-ankle line), in
/// the plane through the hip and the target. A target beyond reach (or
/// closer than the bones can fold) gets the nearest reachable point on the line from the
/// hip towards it; within the last 2% of the leg's length (beyond the given leg's own
/// extension) the reach goes soft, so the leg straightens smoothly. Returns `(knee, ankle)`, or the given ones when the chain is degenerate
/// (zero-length bones or a target on the hip) or anything is not finite. The lock calls
/// [`two_bone_ik_bending`], which is this with a bend hint for straight knees.
#[cfg(test)]
pub(crate) fn two_bone_ik(
    hip: [f32; 3],
    knee: [f32; 3],
    ankle: [f32; 3],
    target: [f32; 3],
) -> ([f32; 3], [f32; 3]) {
    two_bone_ik_bending(hip, knee, ankle, target, None)
}

/// The unit direction in which the knee stands off the hip-ankle line, when it does by
/// more than 5% of the thigh (about 6 degrees of bend; a straighter leg's is noise).
pub(crate) fn knee_bend(hip: [f32; 3], knee: [f32; 3], ankle: [f32; 3]) -> Option<[f32; 3]> {
    let (thigh, leg) = (sub(knee, hip), sub(ankle, hip));
    let ll = dot(leg, leg);
    if !(ll > 1e-12 && ll.is_finite()) {
        return None;
    }
    let t = dot(thigh, leg) / ll;
    let off = [
        thigh[0] - leg[0] * t,
        thigh[1] - leg[1] * t,
        thigh[2] - leg[2] * t,
    ];
    let n = libm::sqrtf(dot(off, off));
    let l1 = libm::sqrtf(dot(thigh, thigh));
    (n > 0.05 * l1 && n.is_finite()).then(|| [off[0] / n, off[1] / n, off[2] / n])
}

/// [`two_bone_ik`], with the knee bent towards `bend` (a direction; its part across the
/// hip-target line is used) when given and not along that line, instead of the given
/// knee's own bend: for a caller that knows which way the knee bends where the given leg
/// is straight and its own bend says nothing.
pub(crate) fn two_bone_ik_bending(
    hip: [f32; 3],
    knee: [f32; 3],
    ankle: [f32; 3],
    target: [f32; 3],
    bend: Option<[f32; 3]>,
) -> ([f32; 3], [f32; 3]) {
    let unchanged = (knee, ankle);
    let l1 = norm(sub(knee, hip));
    let l2 = norm(sub(ankle, knee));
    let d = sub(target, hip);
    let dist = norm(d);
    if !(l1 > 1e-6 && l2 > 1e-6 && dist > 1e-6 && dist.is_finite()) {
        return unchanged;
    }
    let dir = scale(d, 1.0 / dist);
    // Soft reach near full extension (the usual soft IK): past `thr` the reach approaches
    // the leg's length exponentially instead of hitting it, so the knee straightens
    // smoothly rather than snapping (the knee's height over the hip-ankle line has an
    // infinite slope at full extension). `thr` is never below the given leg's own
    // extension, so a target on the given ankle is met exactly.
    let full = l1 + l2;
    let given = norm(sub(ankle, hip)).min(full);
    let thr = (full * (1.0 - SOFT_REACH)).max(given);
    let soft = full - thr;
    let reach = if dist <= thr {
        dist
    } else if soft > 1e-6 {
        full - soft * libm::expf(-(dist - thr) / soft)
    } else {
        full
    };
    // max/min, not f32::clamp: its min <= max assertion would pull float formatting into
    // the no_std build.
    let reach = reach.max(libm::fabsf(l1 - l2)).min(full);
    if reach < 1e-6 {
        return unchanged;
    }
    // Distance from the hip along `dir` to the knee's foot point, and the knee's height
    // above that line; a <= l1 whenever |l1 - l2| <= reach <= l1 + l2.
    let a = (l1 * l1 - l2 * l2 + reach * reach) / (2.0 * reach);
    let h = libm::sqrtf((l1 * l1 - a * a).max(0.0));
    // The bend direction: the given knee's offset from the given hip-ankle line (the
    // leg's own bend, stable however far the target moved), made perpendicular to the
    // new line; for a straight given leg, its offset from the hip-target line.
    let v = sub(knee, hip);
    let given = sub(ankle, hip);
    let gl = norm(given);
    let mut pole = [0.0f32; 3];
    if let Some(b) = bend.filter(|b| finite(*b)) {
        let across = sub(b, scale(dir, dot(b, dir)));
        if norm(across) > 1e-3 * norm(b) {
            pole = across;
        }
    }
    if norm(pole) < 1e-6 && gl > 1e-6 {
        let g = scale(given, 1.0 / gl);
        let bend = sub(v, scale(g, dot(v, g)));
        if norm(bend) > 1e-3 * l1 {
            pole = sub(bend, scale(dir, dot(bend, dir)));
        }
    }
    if norm(pole) < 1e-6 {
        pole = sub(v, scale(dir, dot(v, dir)));
    }
    if norm(pole) < 1e-6 {
        // A straight leg pointing at the target: any perpendicular will do; take the
        // world axis least aligned with the leg.
        let ax = [
            libm::fabsf(dir[0]),
            libm::fabsf(dir[1]),
            libm::fabsf(dir[2]),
        ];
        let axis = if ax[0] <= ax[1] && ax[0] <= ax[2] {
            [1.0, 0.0, 0.0]
        } else if ax[1] <= ax[2] {
            [0.0, 1.0, 0.0]
        } else {
            [0.0, 0.0, 1.0]
        };
        pole = sub(axis, scale(dir, dot(axis, dir)));
    }
    let pn = norm(pole);
    if pn < 1e-9 {
        return unchanged;
    }
    let pole = scale(pole, 1.0 / pn);
    let new_knee = add(add(hip, scale(dir, a)), scale(pole, h));
    let new_ankle = add(hip, scale(dir, reach));
    if finite(new_knee) && finite(new_ankle) {
        (new_knee, new_ankle)
    } else {
        unchanged
    }
}

/// Locks every leg of `blob` in `out` (`frames` frames of `j` joints), using `scratch`
/// (at least `frames` entries).
// Not inlined: restore is reached from several C ABI entry points, and one copy of the
// foot code is enough (the WASM module).
#[inline(never)]
pub(crate) fn lock_feet(
    blob: &Blob,
    out: &mut [[f32; 3]],
    j: usize,
    frames: usize,
    p: &LockParams,
    scratch: &mut [[f32; 3]],
) {
    for leg in blob.legs().iter() {
        let mut below = [false; MAX_JOINTS];
        let a = leg.ankle as usize;
        if let Some(b) = below.get_mut(a) {
            *b = true;
        }
        // Parents precede children, so one forward pass marks every descendant.
        for q in a.saturating_add(1)..j {
            let under = blob
                .parent(q)
                .and_then(|p| below.get(p).copied())
                .unwrap_or(false);
            if let Some(b) = below.get_mut(q) {
                *b = under;
            }
        }
        if let Some(b) = below.get_mut(a) {
            *b = false;
        }
        lock_leg(out, j, frames, &leg, &below, p, scratch);
    }
}

/// Locks one leg. `below[q]` marks the joints that move rigidly with the ankle;
/// `corr` is scratch of at least `frames` entries (horizontal correction x, z and an
/// in-contact flag per frame).
pub(crate) fn lock_leg(
    out: &mut [[f32; 3]],
    j: usize,
    frames: usize,
    leg: &LegChain,
    below: &[bool],
    p: &LockParams,
    corr: &mut [[f32; 3]],
) {
    let (hip, knee, ankle) = (leg.hip as usize, leg.knee as usize, leg.ankle as usize);
    if frames < 3 || hip >= j || knee >= j || ankle >= j {
        return;
    }
    let Some(corr) = corr.get_mut(..frames) else {
        return;
    };
    for c in corr.iter_mut() {
        *c = [0.0; 3];
    }
    let last = frames.saturating_sub(1);
    let blend = p.blend.max(1);
    let pos = |out: &[[f32; 3]], t: usize| out.get(at(t, j, ankle)).copied();
    let down =
        |out: &[[f32; 3]], t: usize| pos(out, t).is_some_and(|a| a[1] - leg.rest_height < p.height);
    let speed = |out: &[[f32; 3]], t: usize| {
        let (lo, hi) = (t.saturating_sub(1), t.saturating_add(1).min(last));
        match (pos(out, lo), pos(out, hi)) {
            (Some(a), Some(b)) if hi > lo => {
                let d = sub(b, a);
                libm::sqrtf(d[0] * d[0] + d[2] * d[2]) * p.fps / (hi.saturating_sub(lo)) as f32
            }
            _ => f32::INFINITY,
        }
    };

    // 1 + 2: contacts and their corrections (flag 1 in corr[t][2]).
    let planted = |out: &[[f32; 3]], t: usize| down(out, t) && speed(out, t) < p.speed;
    let (Some(first), Some(end)) = (pos(out, 0), pos(out, last)) else {
        return;
    };
    let mut t = 0usize;
    // Contacts keep at least half a blend of free frames between them, so a foot that
    // moves on from one lock to the next does so over several frames, not in one.
    let gap = (blend / 2).max(1);
    let mut free_from = 0usize;
    while t < frames {
        if !planted(out, t) {
            t = t.saturating_add(1);
            continue;
        }
        // The core: a run of planted frames; its mean is where the foot stands.
        let c0 = t;
        let (mut sum, mut n) = ([0.0f32; 3], 0u32);
        while t < frames && planted(out, t) {
            if let Some(a) = pos(out, t) {
                sum = add(sum, a);
                n = n.saturating_add(1);
            }
            t = t.saturating_add(1);
        }
        let c1 = t.saturating_sub(1);
        if n == 0 {
            continue;
        }
        let mean = scale(sum, 1.0 / n as f32);
        let near_within = |out: &[[f32; 3]], u: usize, l: [f32; 3], r: f32| {
            pos(out, u).is_some_and(|a| {
                let (dx, dz) = (a[0] - l[0], a[2] - l[2]);
                libm::sqrtf(dx * dx + dz * dz) <= r
            })
        };
        let near = |out: &[[f32; 3]], u: usize, l: [f32; 3]| near_within(out, u, l, p.radius);
        // Grow over the down frames around the core that stay near the plant: the
        // touch-down slide before it and the roll-off after it (absorbing later cores
        // that are near too).
        let mut s = c0.max(free_from);
        while s > free_from
            && down(out, s.saturating_sub(1))
            && near(out, s.saturating_sub(1), mean)
        {
            s = s.saturating_sub(1);
        }
        let mut e = c1;
        while e < last && down(out, e.saturating_add(1)) && near(out, e.saturating_add(1), mean) {
            e = e.saturating_add(1);
        }
        t = e.saturating_add(1);
        if s > e {
            continue;
        }
        let lock_at = |s: usize, e: usize, u: usize| -> [f32; 3] {
            match (s == 0, e == last) {
                // Held over the whole motion: drift from the first frame's position to
                // the last's, so both ends stay exact.
                (true, true) => {
                    let w = smoothstep(u as f32 / last as f32);
                    add(first, scale(sub(end, first), w))
                }
                (true, false) => first,
                (false, true) => end,
                (false, false) => mean,
            }
        };
        // A contact holding the first (last) frame keeps the exact pose's foot, which may
        // stand farther from the database's than a slide would (a wider stance fading
        // out): twice the radius, so that stance stays until the foot lifts.
        let holds = |out: &[[f32; 3]], s: usize, e: usize| {
            let r = if s == 0 || e == last {
                2.0 * p.radius
            } else {
                p.radius
            };
            (s..=e).all(|u| near_within(out, u, lock_at(s, e, u), r))
        };
        // A contact that stops short of the first (last) frame by less than a blend, the
        // foot down all the way, is held to that frame: its lock is then where the exact
        // start (end) pose puts the foot. Otherwise the foot would have to get from the
        // lock back onto the exact pose in the frames left, a snap of several m/s.
        let (mut s, mut e) = (s, e);
        let to_end = e < last && last.saturating_sub(e) < blend && (e..=last).all(|u| down(out, u));
        let to_start = s > 0 && free_from == 0 && s < blend && (0..=s).all(|u| down(out, u));
        if to_end || to_start {
            let (s2, e2) = (if to_start { 0 } else { s }, if to_end { last } else { e });
            if holds(out, s2, e2) {
                (s, e) = (s2, e2);
                t = e.saturating_add(1);
            }
        }
        // A core that slides past the radius (or an end the lock cannot hold) is a
        // deliberate slide: left as animated.
        if !holds(out, s, e) {
            continue;
        }
        let lock_at = |u: usize| lock_at(s, e, u);
        for u in s..=e {
            if let (Some(a), Some(c)) = (pos(out, u), corr.get_mut(u)) {
                let l = lock_at(u);
                *c = [l[0] - a[0], l[2] - a[2], 1.0];
            }
        }
        free_from = e.saturating_add(1).saturating_add(gap);
    }

    // 3: blend between contacts (and to zero at the ends). The blend mixes positions,
    // not offsets: the ankle goes from the animated path to the lock with a weight whose
    // slope is zero where it reaches the lock, so the ankle arrives at rest.
    let lock_of = |out: &[[f32; 3]], corr: &[[f32; 3]], i: usize| -> Option<[f32; 2]> {
        let (a, c) = (pos(out, i)?, corr.get(i)?);
        Some([a[0] + c[0], a[2] + c[1]])
    };
    let mut t = 0usize;
    while t < frames {
        if corr.get(t).is_some_and(|c| c[2] != 0.0) {
            t = t.saturating_add(1);
            continue;
        }
        let g0 = t;
        while t < frames && corr.get(t).is_some_and(|c| c[2] == 0.0) {
            t = t.saturating_add(1);
        }
        // Gap g0..t; contacts (if any) end at g0 - 1 and start at t.
        let left = g0.checked_sub(1).and_then(|i| lock_of(out, corr, i));
        let right = lock_of(out, corr, t);
        for u in g0..t {
            let Some(x) = pos(out, u) else { continue };
            let from_left = u.saturating_sub(g0) as f32 + 1.0;
            let to_right = t.saturating_sub(u) as f32;
            // Target (x, z) and its weight against the animated path.
            let (target, w) = match (left, right) {
                (Some(l), Some(r)) => {
                    let span = t.saturating_sub(g0) as f32 + 1.0;
                    if span < 2.0 * blend as f32 {
                        // Close contacts: from one lock to the next by smoothstep, plus
                        // the animated path's own bulge off its chord (windowed by
                        // 16 f²(1 - f)², zero with zero slope at both ends, 1 halfway):
                        // at rest on each lock,
                        // the swing's shape kept in between.
                        let (Some(xl), Some(xr)) =
                            (g0.checked_sub(1).and_then(|i| pos(out, i)), pos(out, t))
                        else {
                            continue;
                        };
                        let f = from_left / span;
                        let k = smoothstep(f);
                        let g = f * (1.0 - f);
                        let bulge = 16.0 * g * g;
                        let dev = |a: f32, pl: f32, pr: f32| a - (pl + (pr - pl) * k);
                        (
                            [
                                l[0] + (r[0] - l[0]) * k + bulge * dev(x[0], xl[0], xr[0]),
                                l[1] + (r[1] - l[1]) * k + bulge * dev(x[2], xl[2], xr[2]),
                            ],
                            1.0,
                        )
                    } else {
                        let wl = 1.0 - smoothstep(from_left / blend as f32);
                        let wr = 1.0 - smoothstep(to_right / blend as f32);
                        if wl >= wr {
                            (l, wl)
                        } else {
                            (r, wr)
                        }
                    }
                }
                (Some(l), None) => {
                    // Back on the animated path by the last frame.
                    let b = blend.min(last.saturating_sub(g0).saturating_add(1)).max(1);
                    (l, 1.0 - smoothstep(from_left / b as f32))
                }
                (None, Some(r)) => {
                    // From the animated path on the first frame.
                    let b = blend.min(t).max(1);
                    (r, 1.0 - smoothstep(to_right / b as f32))
                }
                (None, None) => ([x[0], x[2]], 0.0),
            };
            if let Some(o) = corr.get_mut(u) {
                // Flag 0 stays: gap entries are written behind the scan.
                *o = [(target[0] - x[0]) * w, (target[1] - x[2]) * w, 0.0];
            }
        }
    }

    // 4: IK, frame by frame; the first and last frames are never touched. Where the
    // animated knee is (nearly) straight its own bend says nothing about which way to
    // fold it, and the IK's fallback could fold it backwards for a frame; there the knee
    // bends the way the nearest earlier bent frame's does (the first bent frame's, before
    // any), carried along the scan.
    let leg_at = |out: &[[f32; 3]], u: usize| {
        Some((
            out.get(at(u, j, hip)).copied()?,
            out.get(at(u, j, knee)).copied()?,
            out.get(at(u, j, ankle)).copied()?,
        ))
    };
    let bend_at =
        |out: &[[f32; 3]], u: usize| leg_at(out, u).and_then(|(h, k, a)| knee_bend(h, k, a));
    let mut carried = (0..frames).find_map(|u| bend_at(out, u));
    // With a knee rate: the largest change of the bend's correction (IK bend minus
    // animated bend) from one frame to the next, and the previous frame's correction.
    let limited = p.knee_rate.is_finite() && p.knee_rate >= 0.0 && p.fps > 0.0;
    let max_step = p.knee_rate / p.fps;
    let mut prev_turn = 0.0f32;
    for (u, c) in corr.iter().enumerate().take(last) {
        let own = bend_at(out, u);
        if own.is_some() {
            carried = own;
        }
        // A frame without correction is left alone, unless a limited bend is still
        // catching up there.
        let idle = c[0] == 0.0 && c[1] == 0.0;
        if u == 0 || (idle && (!limited || prev_turn == 0.0)) {
            continue;
        }
        let Some((h, k, a)) = leg_at(out, u) else {
            continue;
        };
        let target = [a[0] + c[0], a[1], a[2] + c[1]];
        // A bent knee keeps its own bend (the plain IK, bit for bit).
        let hint = if own.is_some() { None } else { carried };
        let (mut nk, mut na) = two_bone_ik_bending(h, k, a, target, hint);
        if limited {
            let (l1, l2) = (norm(sub(k, h)), norm(sub(a, k)));
            let (given, solved) = (norm(sub(a, h)), norm(sub(na, h)));
            if l1 > 1e-6 && l2 > 1e-6 && solved > 1e-6 {
                let base = bend_of(l1, l2, given);
                let turn = bend_of(l1, l2, solved) - base;
                let kept = turn.max(prev_turn - max_step).min(prev_turn + max_step);
                if kept != turn {
                    // The same direction from the hip, at the reach of the kept bend.
                    let reach = reach_of(l1, l2, base + kept);
                    let aim = add(h, scale(sub(na, h), reach / solved));
                    (nk, na) = two_bone_ik_bending(h, k, a, aim, hint);
                }
                // Back to rest only once the kept bend is the animated one.
                prev_turn = if libm::fabsf(kept) < 1e-4 && idle {
                    0.0
                } else {
                    kept
                };
            }
        }
        let moved = sub(na, a);
        if let Some(o) = out.get_mut(at(u, j, knee)) {
            *o = nk;
        }
        if let Some(o) = out.get_mut(at(u, j, ankle)) {
            *o = na;
        }
        for (q, b) in below.iter().enumerate().take(j) {
            if *b {
                if let Some(o) = out.get_mut(at(u, j, q)) {
                    *o = add(*o, moved);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use heapless::Vec;

    /// Longest test clip, in frames.
    const MAX_FRAMES: usize = 41;
    /// The positions of a test clip: 4 joints (hip, knee, ankle, toe) a frame.
    type Clip = Vec<[f32; 3], { MAX_FRAMES * 4 }>;

    /// `frames` zeroed positions: the scratch `lock_leg` needs.
    fn zeroed(frames: usize) -> Vec<[f32; 3], MAX_FRAMES> {
        let mut scratch = Vec::new();
        scratch.resize(frames, [0.0; 3]).unwrap();
        scratch
    }

    fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
        norm(sub(a, b))
    }

    #[test]
    fn ik_meets_a_reachable_target_and_keeps_bone_lengths() {
        let (h, k, a) = ([0.0, 1.0, 0.0], [0.0, 0.55, 0.1], [0.0, 0.1, 0.0]);
        let (l1, l2) = (dist(h, k), dist(k, a));
        for target in [[0.05, 0.1, 0.0], [0.0, 0.2, -0.1], [-0.1, 0.15, 0.08], a] {
            let (nk, na) = two_bone_ik(h, k, a, target);
            assert!(dist(na, target) < 1e-5, "{na:?} vs {target:?}");
            assert!((dist(h, nk) - l1).abs() < 1e-5);
            assert!((dist(nk, na) - l2).abs() < 1e-5);
            // The knee still bends forward (+z), as the animated one did.
            assert!(nk[2] > 0.0, "{nk:?}");
        }
    }

    #[test]
    fn ik_bends_a_straight_leg_towards_the_hint() {
        // A straight leg, the target pulled in: on its own the IK picks some side.
        let (h, k, a) = ([0.0, 1.0, 0.0], [0.0, 0.55, 0.0], [0.0, 0.1, 0.0]);
        let target = [0.0, 0.3, 0.05];
        for hint in [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]] {
            let (nk, na) = two_bone_ik_bending(h, k, a, target, Some(hint));
            assert!(dist(na, target) < 1e-4, "{na:?}");
            assert!((dist(nk, h) - 0.45).abs() < 1e-4 && (dist(na, nk) - 0.45).abs() < 1e-4);
            // The knee stands off the hip-target line on the hint's side.
            let mid = [0.0, 0.65, 0.025];
            assert!(dot(sub(nk, mid), hint) > 0.1, "hint {hint:?}: knee {nk:?}");
        }
        // Without a hint (or with one along the leg) it is the plain IK.
        let plain = two_bone_ik(h, k, a, target);
        assert_eq!(two_bone_ik_bending(h, k, a, target, None), plain);
        let along = sub(target, h);
        assert_eq!(two_bone_ik_bending(h, k, a, target, Some(along)), plain);
    }

    #[test]
    fn ik_out_of_reach_is_clamped_without_nan() {
        let (h, k, a) = ([0.0, 1.0, 0.0], [0.0, 0.55, 0.1], [0.0, 0.1, 0.0]);
        let (l1, l2) = (dist(h, k), dist(k, a));
        for target in [
            [0.0, -5.0, 0.0],
            [3.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.999, 0.0],
        ] {
            let (nk, na) = two_bone_ik(h, k, a, target);
            assert!(finite(nk) && finite(na));
            assert!((dist(h, nk) - l1).abs() < 1e-5, "{target:?}");
            assert!((dist(nk, na) - l2).abs() < 1e-5, "{target:?}");
        }
        // A nearly straight leg whose ankle moves forward keeps bending forward (relative
        // to the new hip-target line the given knee lies behind).
        let (k2, a2) = ([0.0, 0.55, 0.01], [0.0, 0.1, 0.0]);
        let (nk, na) = two_bone_ik(h, k2, a2, [0.0, 0.15, 0.15]);
        let d = sub(na, h);
        let off = sub(sub(nk, h), scale(d, dot(sub(nk, h), d) / dot(d, d)));
        assert!(off[2] > 0.0 && dist(na, [0.0, 0.15, 0.15]) < 1e-5, "{nk:?}");
        // Beyond reach: the leg points straight at the target.
        let (_, na) = two_bone_ik(h, k, a, [0.0, -5.0, 0.0]);
        assert!((dist(h, na) - (l1 + l2)).abs() < 1e-5 && na[0].abs() < 1e-6);
        // Degenerate and non-finite inputs come back unchanged.
        assert_eq!(two_bone_ik(h, h, a, [0.0; 3]), (h, a));
        assert_eq!(two_bone_ik(h, k, a, [f32::NAN; 3]), (k, a));
        // A straight leg still gets a bend.
        let (nk, na) = two_bone_ik(h, [0.0, 0.5, 0.0], [0.0, 0.0, 0.0], [0.0, 0.3, 0.0]);
        assert!(dist(na, [0.0, 0.3, 0.0]) < 1e-5 && (dist(h, nk) - 0.5).abs() < 1e-5);
    }

    /// Three joints (hip, knee, ankle) and a toe under the ankle; the ankle slides
    /// slowly (0.09 m/s) on the floor from frame 10 to 30 and is lifted elsewhere.
    fn sliding(frames: usize) -> Clip {
        let mut out = Clip::new();
        for t in 0..frames {
            let x = 0.003 * (t.clamp(10, 30) - 10) as f32;
            let y = if (10..=30).contains(&t) { 0.1 } else { 0.3 };
            let ankle = [x, y, 0.0];
            let frame = [
                [0.0, 1.0, 0.0],
                [0.0, 0.55, 0.12],
                ankle,
                [ankle[0], y - 0.08, 0.15],
            ];
            out.extend_from_slice(&frame).unwrap();
        }
        out
    }

    fn params() -> LockParams {
        LockParams {
            height: 0.03,
            speed: 0.5,
            blend: 4,
            radius: 0.3,
            fps: 30.0,
            knee_rate: f32::INFINITY,
        }
    }

    #[test]
    fn a_sliding_planted_foot_is_locked() {
        let frames = 41;
        let leg = leg_of_four();
        let mut out = sliding(frames);
        let orig = out.clone();
        let mut scratch = zeroed(frames);
        let below = [false, false, false, true];
        lock_leg(&mut out, 4, frames, &leg, &below, &params(), &mut scratch);
        let ankle = |o: &[[f32; 3]], t: usize| o[t * 4 + 2];
        // Held at one horizontal position through the contact, height as animated.
        let held = ankle(&out, 10);
        for t in 10..=30 {
            let a = ankle(&out, t);
            assert!(
                (a[0] - held[0]).abs() < 1e-4 && (a[2] - held[2]).abs() < 1e-4,
                "{t}"
            );
            assert!((a[1] - 0.1).abs() < 1e-4);
        }
        // Ends untouched, frames far from the contact untouched.
        assert_eq!(&out[..4], &orig[..4]);
        assert_eq!(&out[40 * 4..], &orig[40 * 4..]);
        assert_eq!(out[2 * 4 + 2], orig[2 * 4 + 2]);
        for t in 0..frames {
            let f = &out[t * 4..t * 4 + 4];
            let g = &orig[t * 4..t * 4 + 4];
            // Bone lengths kept, the toe moves with the ankle.
            assert!((dist(f[0], f[1]) - dist(g[0], g[1])).abs() < 1e-5);
            assert!((dist(f[1], f[2]) - dist(g[1], g[2])).abs() < 1e-5);
            assert!(dist(sub(f[3], f[2]), sub(g[3], g[2])) < 1e-5);
            // The hip never moves.
            assert_eq!(f[0], g[0]);
        }
        // Blend: no horizontal frame-to-frame step much bigger than the animation's own.
        let flat = |a: [f32; 3]| [a[0], 0.0, a[2]];
        for t in 1..frames {
            let step = dist(flat(ankle(&out, t)), flat(ankle(&out, t - 1)));
            assert!(step < 0.02, "{t}: {step}");
        }
    }

    #[test]
    fn a_straight_knee_pulled_into_a_bend_folds_like_its_neighbours() {
        let frames = 41;
        let leg = leg_of_four();
        let below = [false, false, false, true];
        // The sliding clip (knee bent towards +z), with the knee exactly on the hip-ankle
        // line in frames 22 to 28: there the lock pulls the ankle back towards the hip
        // (the contact's mean is frame 20's), so the straight leg must bend, and its own
        // bend says nothing about which way.
        let mut out = sliding(frames);
        for t in 22..=28 {
            let (h, a) = (out[t * 4], out[t * 4 + 2]);
            out[t * 4 + 1] = scale(add(h, a), 0.5);
        }
        let orig = out.clone();
        let mut scratch = zeroed(frames);
        lock_leg(&mut out, 4, frames, &leg, &below, &params(), &mut scratch);
        let mut bent = 0;
        for t in 22..=28 {
            let (h, k, a) = (out[t * 4], out[t * 4 + 1], out[t * 4 + 2]);
            assert!(
                dist(a, orig[t * 4 + 2]) > 1e-4,
                "frame {t}: the lock moved no ankle"
            );
            let d = sub(a, h);
            let off = sub(sub(k, h), scale(d, dot(sub(k, h), d) / dot(d, d)));
            if norm(off) > 1e-3 {
                bent += 1;
                // The bend of frames 0 to 21 (+z), not sideways or backwards.
                assert!(off[2] > 0.9 * norm(off), "frame {t}: {off:?}");
            }
        }
        assert!(bent >= 3, "{bent}");
    }

    #[test]
    fn a_knee_rate_bounds_how_fast_the_lock_turns_a_knee() {
        let frames = 41;
        let leg = leg_of_four();
        let below = [false, false, false, true];
        let orig = sliding(frames);
        let bend = |o: &[[f32; 3]], t: usize| {
            let (h, k, a) = (o[t * 4], o[t * 4 + 1], o[t * 4 + 2]);
            bend_of(dist(h, k), dist(k, a), dist(h, a))
        };
        // The largest frame-to-frame change of the lock's bend correction.
        let fastest = |o: &[[f32; 3]]| {
            (1..frames)
                .map(|t| {
                    let c = |t| bend(o, t) - bend(&orig, t);
                    libm::fabsf(c(t) - c(t - 1))
                })
                .fold(0.0f32, f32::max)
        };
        let mut free = orig.clone();
        let mut scratch = zeroed(frames);
        lock_leg(&mut free, 4, frames, &leg, &below, &params(), &mut scratch);
        let p = LockParams {
            knee_rate: 0.05,
            ..params()
        };
        let mut slow = orig.clone();
        lock_leg(&mut slow, 4, frames, &leg, &below, &p, &mut scratch);
        let step = p.knee_rate / p.fps;
        assert!(
            fastest(&free) > 2.0 * step,
            "the test needs a lock that turns the knee"
        );
        assert!(fastest(&slow) <= step + 1e-4, "{} > {step}", fastest(&slow));
        // The ankle still moves towards the lock, bone lengths are kept, the ends and the
        // frames after the catch-up are the animation's.
        let ankle_x = |o: &[[f32; 3]], t: usize| o[t * 4 + 2][0];
        assert!(
            (ankle_x(&slow, 30) - ankle_x(&free, 30)).abs()
                < (ankle_x(&orig, 30) - ankle_x(&free, 30)).abs()
        );
        for t in 0..frames {
            let (f, g) = (&slow[t * 4..t * 4 + 4], &orig[t * 4..t * 4 + 4]);
            assert!((dist(f[0], f[1]) - dist(g[0], g[1])).abs() < 1e-5);
            assert!((dist(f[1], f[2]) - dist(g[1], g[2])).abs() < 1e-5);
        }
        assert_eq!(&slow[..4], &orig[..4]);
        assert_eq!(&slow[40 * 4..], &orig[40 * 4..]);
    }

    #[test]
    fn fast_or_high_feet_and_far_locks_are_left_alone() {
        let frames = 41;
        let leg = leg_of_four();
        let below = [false, false, false, true];
        let mut scratch = zeroed(frames);
        // A contact that would need more than the radius.
        let mut out = sliding(frames);
        let orig = out.clone();
        let p = LockParams {
            radius: 0.01,
            ..params()
        };
        lock_leg(&mut out, 4, frames, &leg, &below, &p, &mut scratch);
        assert_eq!(out, orig);
        // Nothing slow enough.
        let p = LockParams {
            speed: 0.01,
            ..params()
        };
        lock_leg(&mut out, 4, frames, &leg, &below, &p, &mut scratch);
        assert_eq!(out, orig);
        // A rest height far below: never down.
        let low = LegChain {
            rest_height: -1.0,
            ..leg
        };
        lock_leg(&mut out, 4, frames, &low, &below, &params(), &mut scratch);
        assert_eq!(out, orig);
        // Too little scratch or bad joints: nothing happens, nothing panics.
        lock_leg(
            &mut out,
            4,
            frames,
            &leg,
            &below,
            &params(),
            &mut scratch[..3],
        );
        let bad = LegChain { ankle: 9, ..leg };
        lock_leg(&mut out, 4, frames, &bad, &below, &params(), &mut scratch);
        assert_eq!(out, orig);
    }

    #[test]
    fn a_contact_on_the_first_frame_keeps_the_start() {
        let frames = 20;
        let leg = leg_of_four();
        // Planted from frame 0 to 12, sliding slowly.
        let mut out = Clip::new();
        for t in 0..frames {
            let y = if t <= 12 { 0.1 } else { 0.3 };
            let frame = [
                [0.0, 1.0, 0.0],
                [0.0, 0.55, 0.12],
                [0.004 * t as f32, y, 0.0],
                [0.004 * t as f32, 0.02, 0.15],
            ];
            out.extend_from_slice(&frame).unwrap();
        }
        let orig = out.clone();
        let mut scratch = zeroed(frames);
        lock_leg(
            &mut out,
            4,
            frames,
            &leg,
            &[false, false, false, true],
            &params(),
            &mut scratch,
        );
        assert_eq!(&out[..4], &orig[..4]);
        for t in 0..=12 {
            assert!((out[t * 4 + 2][0] - orig[2][0]).abs() < 1e-5, "{t}");
        }
    }

    #[test]
    fn a_contact_just_short_of_the_last_frame_is_held_to_it() {
        // Lifted for frames 0..5, then down; the last frames slide fast onto where the
        // exact end pose puts the foot (an end fade), farther than the radius.
        let frames = 30;
        let fade = [0.03, 0.07, 0.11, 0.15, 0.17];
        let mut out = Clip::new();
        for t in 0..frames {
            let x = if t >= 25 { fade[t - 25] } else { 0.0 };
            let y = if t < 5 { 0.3 } else { 0.1 };
            let frame = [
                [0.0, 1.0, 0.0],
                [0.0, 0.55, 0.2],
                [x, y, 0.0],
                [x, 0.02, 0.15],
            ];
            out.extend_from_slice(&frame).unwrap();
        }
        let orig = out.clone();
        let mut scratch = zeroed(frames);
        lock_leg(
            &mut out,
            4,
            frames,
            &leg_of_four(),
            &[false, false, false, true],
            &LockParams {
                radius: 0.1,
                ..params()
            },
            &mut scratch,
        );
        assert_eq!(&out[(frames - 1) * 4..], &orig[(frames - 1) * 4..]);
        // Held where the end pose stands from touch-down on: no snap at the end.
        for t in 5..frames {
            assert!(
                (out[t * 4 + 2][0] - 0.17).abs() < 1e-4,
                "{t}: {:?}",
                out[t * 4 + 2]
            );
        }
        for t in 20..frames {
            let step = (out[t * 4 + 2][0] - out[(t - 1) * 4 + 2][0]).abs();
            assert!(step < 1e-4, "{t}: {step}");
        }
    }

    fn leg_of_four() -> LegChain {
        LegChain {
            hip: 0,
            knee: 1,
            ankle: 2,
            rest_height: 0.1,
        }
    }
}
