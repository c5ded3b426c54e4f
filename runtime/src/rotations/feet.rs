//! Foot locking for the rotation restore: the position restore's contact rule, lock and
//! two-bone IK ([`crate::restore::feet`]) run on forward kinematics of the restored
//! rotations, and the moved knee and ankle written back as hip, knee and ankle rotations.
//!
//! Per leg of the blob's `leg_chains` (canonical joints), on its source joints (each a
//! plain pick of one source joint, hip → knee → ankle a chain of parents; a leg that is
//! not is left alone):
//!
//! 1. FK of the leg's source joints in every frame (root translation, the rotations along
//!    the chain, the rest offsets of offset set `set` or the animated local translations).
//! 2. The lock of the position restore on those three joints (same options, so the same
//!    contacts a positions-only caller would see, up to the positions' smoothing), with
//!    its two-bone IK: the knee bent the way the clip bends it, or where the clip's knee
//!    is straight (its own bend says nothing) the way the nearest earlier bent frame does,
//!    and turned at most [`KNEE_RATE`] faster than the clip turns it (where the lock would
//!    need more, the ankle lags it for a few frames).
//! 3. Where it moved the ankle, the hip's rotation turns the old thigh onto the new one,
//!    the knee's turns the shin likewise, and the ankle's local
//!    rotation is changed so that the foot keeps its global orientation (toes move rigidly
//!    with it). Bone lengths are the skeleton's, so only rotations change.

use super::quat::{self, Quat};
use crate::blob::{LegChain, RotationsView, SourceSkeleton, MAX_JOINTS};
use crate::restore::feet::{dot, lock_leg, sub, LockParams};

/// Fastest the lock's IK may change a knee's bend against the clip's, rad/s: the rotation
/// lock's cap on [`RestoreOptions::knee_rate`](crate::restore::RestoreOptions::knee_rate)
/// (default 2). Without a limit, a touch-down whose lock the leg can only just reach
/// straightened a knee at 13.8 rad/s where the clip turned it at 4.4.
pub(crate) const KNEE_RATE: f32 = 1.0;

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The shortest rotation that turns direction `u` onto direction `v` (identity for a zero
/// or non-finite vector).
pub(crate) fn from_to(u: [f32; 3], v: [f32; 3]) -> Quat {
    let (nu, nv) = (libm::sqrtf(dot(u, u)), libm::sqrtf(dot(v, v)));
    if !(nu > 1e-9 && nv > 1e-9 && nu.is_finite() && nv.is_finite()) {
        return quat::IDENTITY;
    }
    let (u, v) = (
        [u[0] / nu, u[1] / nu, u[2] / nu],
        [v[0] / nv, v[1] / nv, v[2] / nv],
    );
    let d = dot(u, v);
    if d < -0.999_999 {
        // Opposite: half a turn about any axis perpendicular to u.
        let axis = if libm::fabsf(u[0]) < 0.9 {
            cross(u, [1.0, 0.0, 0.0])
        } else {
            cross(u, [0.0, 1.0, 0.0])
        };
        return quat::normalize([0.0, axis[0], axis[1], axis[2]]);
    }
    let c = cross(u, v);
    quat::normalize([1.0 + d, c[0], c[1], c[2]])
}

/// A leg on the source skeleton: the joints from the root down to its ankle, root first.
struct SourceLeg {
    chain: [usize; MAX_JOINTS],
    len: usize,
}

impl SourceLeg {
    /// The source chain of canonical leg `leg`, when each of its joints is one source
    /// joint and hip → knee → ankle are parent and child.
    fn of(sk: &SourceSkeleton, leg: &LegChain) -> Option<SourceLeg> {
        let pick = |c: u16| match sk.canonical_source(c as usize) {
            Some((a, b)) if a == b => Some(a),
            _ => None,
        };
        let (hip, knee, ankle) = (pick(leg.hip)?, pick(leg.knee)?, pick(leg.ankle)?);
        if sk.parent(ankle) != Some(knee) || sk.parent(knee) != Some(hip) {
            return None;
        }
        // Up from the ankle to the root, then reversed.
        let mut chain = [0usize; MAX_JOINTS];
        let mut len = 0usize;
        let mut q = Some(ankle);
        while let Some(j) = q {
            *chain.get_mut(len)? = j;
            len = len.checked_add(1)?;
            q = sk.parent(j);
        }
        chain.get_mut(..len)?.reverse();
        (len >= 3).then_some(SourceLeg { chain, len })
    }

    fn joints(&self) -> &[usize] {
        self.chain.get(..self.len).unwrap_or(&[])
    }
}

/// Global rotations and positions of a leg's chain in one frame (root first; the last
/// three are hip, knee and ankle).
struct ChainPose {
    global: [Quat; MAX_JOINTS],
    pos: [[f32; 3]; MAX_JOINTS],
    len: usize,
}

impl ChainPose {
    fn hka(&self) -> Option<[usize; 3]> {
        let n = self.len;
        Some([n.checked_sub(3)?, n.checked_sub(2)?, n.checked_sub(1)?])
    }
}

/// FK of `leg` in one frame: `rot` the frame's local rotations, `tr` its translation slots.
fn chain_pose(
    sk: &SourceSkeleton,
    set: usize,
    leg: &SourceLeg,
    rot: &[Quat],
    tr: &[[f32; 3]],
) -> Option<ChainPose> {
    let mut p = ChainPose {
        global: [quat::IDENTITY; MAX_JOINTS],
        pos: [[0.0; 3]; MAX_JOINTS],
        len: leg.len,
    };
    for (i, &j) in leg.joints().iter().enumerate() {
        let local = *rot.get(j)?;
        if i == 0 {
            // The chain starts at the root: global rotation and translation slot 0.
            *p.global.first_mut()? = local;
            *p.pos.first_mut()? = *tr.first()?;
            continue;
        }
        let parent = i.checked_sub(1)?;
        let placed = (*p.global.get(parent)?, *p.pos.get(parent)?);
        let (g, q) = super::fk_step(sk, set, j, placed, local, tr)?;
        *p.global.get_mut(i)? = g;
        *p.pos.get_mut(i)? = q;
    }
    Some(p)
}

/// Locks the feet of `frames` frames of restored rotations and translations (frame-major,
/// as the rotation restore writes them), FK on rest-offset set `set`. `scratch` and `corr`
/// hold at least `3 * frames` and `frames` entries.
#[allow(clippy::too_many_arguments)]
pub(crate) fn lock_rotations(
    legs: &crate::blob::Legs,
    rot: &RotationsView,
    set: usize,
    rotations: &mut [Quat],
    translations: &[[f32; 3]],
    frames: usize,
    p: &LockParams,
    scratch: &mut [[f32; 3]],
    corr: &mut [[f32; 3]],
) {
    let sk = rot.skeleton();
    let (s, slots) = (rot.joints(), rot.translation_slots());
    // FK of the leg in frame `f` of the rotations as they are now.
    let fk = |rotations: &[Quat], f: usize, leg: &SourceLeg| {
        let r = rotations.get(f.saturating_mul(s)..f.saturating_add(1).saturating_mul(s))?;
        let t =
            translations.get(f.saturating_mul(slots)..f.saturating_add(1).saturating_mul(slots))?;
        chain_pose(sk, set, leg, r, t)
    };
    for leg in legs.iter() {
        let Some(source) = SourceLeg::of(sk, &leg) else {
            continue;
        };
        let Some(points) = scratch.get_mut(..frames.saturating_mul(3)) else {
            return;
        };
        // 1: the leg's hip, knee and ankle in every frame.
        for (f, out) in points.chunks_exact_mut(3).enumerate() {
            let pose = fk(rotations, f, &source);
            let Some((pose, [h, k, a])) = pose.and_then(|p| p.hka().map(|i| (p, i))) else {
                return;
            };
            for (o, i) in out.iter_mut().zip([h, k, a]) {
                *o = pose.pos.get(i).copied().unwrap_or([0.0; 3]);
            }
        }
        // 2: the positions' lock on those three joints.
        let three = LegChain {
            hip: 0,
            knee: 1,
            ankle: 2,
            rest_height: leg.rest_height,
        };
        lock_leg(points, 3, frames, &three, &[false; 3], p, corr);
        // 3: rotations that put the knee and ankle where the lock moved them (its IK kept
        // each knee's bend, and a straight knee's nearest earlier one).
        for f in 0..frames {
            let Some(pose) = fk(rotations, f, &source) else {
                return;
            };
            let row = f.saturating_mul(3)..f.saturating_mul(3).saturating_add(3);
            let (Some([h, k, a]), Some(new)) = (pose.hka(), points.get(row)) else {
                return;
            };
            let (Some(&hip), Some(&knee), Some(&ankle)) =
                (pose.pos.get(h), pose.pos.get(k), pose.pos.get(a))
            else {
                return;
            };
            let (Some(&new_knee), Some(&new_ankle)) = (new.get(1), new.get(2)) else {
                return;
            };
            // Frames the lock left alone keep their rotations.
            let moved = |a: [f32; 3], b: [f32; 3]| dot(sub(a, b), sub(a, b)) > 1e-12;
            if !moved(new_ankle, ankle) {
                continue;
            }

            // The hip's parent's global rotation (none for a hip that is the root).
            let g_parent = match h.checked_sub(1) {
                Some(i) => pose.global.get(i).copied(),
                None => Some(quat::IDENTITY),
            };
            let (Some(g_parent), Some(&g_hip), Some(&g_knee), Some(&g_ankle)) = (
                g_parent,
                pose.global.get(h),
                pose.global.get(k),
                pose.global.get(a),
            ) else {
                return;
            };
            let turn_thigh = from_to(sub(knee, hip), sub(new_knee, hip));
            let shin = quat::rotate(turn_thigh, sub(ankle, knee));
            let turn_shin = from_to(shin, sub(new_ankle, new_knee));
            let g_hip2 = quat::normalize(quat::mul(turn_thigh, g_hip));
            let g_knee2 = quat::normalize(quat::mul(turn_shin, quat::mul(turn_thigh, g_knee)));
            let chain = source.joints();
            let (Some(&sh), Some(&sk_), Some(&sa)) = (chain.get(h), chain.get(k), chain.get(a))
            else {
                return;
            };
            let base = f.saturating_mul(s);
            let locals = [
                (sh, quat::mul(quat::conj(g_parent), g_hip2)),
                (sk_, quat::mul(quat::conj(g_hip2), g_knee2)),
                (sa, quat::mul(quat::conj(g_knee2), g_ankle)),
            ];
            for (j, q) in locals {
                if let Some(r) = rotations.get_mut(base.saturating_add(j)) {
                    *r = quat::normalize(q);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f32; 3], b: [f32; 3]) -> bool {
        sub(a, b).iter().all(|d| libm::fabsf(*d) < 1e-5)
    }

    #[test]
    fn from_to_turns_one_direction_onto_the_other() {
        let cases = [
            ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
            ([0.0, -1.0, 0.0], [0.3, -0.9, 0.1]),
            ([1.0, 2.0, 3.0], [-1.0, -2.0, -3.0]),
            ([0.0, 0.0, 2.0], [0.0, 0.0, 5.0]),
        ];
        for (u, v) in cases {
            let q = from_to(u, v);
            let got = quat::rotate(q, u);
            let (nu, nv) = (libm::sqrtf(dot(u, u)), libm::sqrtf(dot(v, v)));
            let want = [v[0] / nv * nu, v[1] / nv * nu, v[2] / nv * nu];
            assert!(close(got, want), "{u:?} -> {v:?}: {got:?}");
        }
        assert_eq!(from_to([0.0; 3], [1.0, 0.0, 0.0]), quat::IDENTITY);
        assert_eq!(
            from_to([f32::NAN, 0.0, 0.0], [1.0, 0.0, 0.0]),
            quat::IDENTITY
        );
    }
}
