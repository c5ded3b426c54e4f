//! Skinning-ready output: local joint rotations of the source skeleton along a path.
//!
//! [`RotationRestoreJob`] takes the same [`PathPlan`] as [`RestoreJob`](crate::restore::RestoreJob)
//! and writes, per output frame, every source joint's local rotation, the root's
//! translation (metres, Y up) and the local translations of the joints the blob lists as
//! animated, for blobs built with the `rotations` section:
//!
//! 1. Database clips give the rotations directly. Each segment is placed by the same walk
//!    as the position restore (`restore::segments`): the root's rotation is turned by the
//!    segment's yaw and the root translation moved with it, so the root's heading and
//!    position carry over every jump, exactly where the positions put them.
//! 2. Across a jump, what is left of the rotation difference at the junction (per joint,
//!    `target · first*`) decays to identity over the next `blend` frames, scaled by the
//!    same smoothstep as the positions' offset (`q_out = (d)^fade · q`, a slerp from the
//!    identity: one-sided, in the spirit of inertialization; default window 10 frames).
//!    A short segment hands its residual on to the next junction, as for positions.
//!    Where the transition network fills the positions around a jump, the rotations are
//!    still blended this way (the network makes positions, not rotations), so forward
//!    kinematics of the rotations differs from the positions inside those gaps by the
//!    network's correction; `tests/tests/end_to_end/rotations.rs` measures it.
//! 3. Retimed to the requested frame count: slerp in time (linear for translations).
//! 4. The root translation meets the start pose's root joint, and the end pose's up to
//!    the floor transform the position restore uses; optional start and end rotations are
//!    met exactly (the end's root up to its heading). Each difference fades in over the
//!    first or last `blend` frames.
//!
//! Animated joints' local translations play as stored (retimed), without blending.
//!
//! No smoothing is applied to the rotations: with no jump and the natural frame count,
//! the output is the database's rotations (up to the 48-bit quantization).
//!
//! 5. **Foot locking**, when asked for
//!    ([`RestoreOptions::foot_lock_rotations`](crate::restore::RestoreOptions::foot_lock_rotations)
//!    with `foot_lock`; off by default): the position restore's contact rule, lock and two-bone IK run on
//!    forward kinematics of these rotations, and the hip, knee and ankle rotations are
//!    turned to put the knee and ankle where the lock moved them (`feet.rs`), so a
//!    character playing the rotations plants its feet as the positions do. FK uses the
//!    rest offsets of the take the path's first segment plays, the skeleton a BVH export
//!    of the result carries.

mod feet;
pub mod quat;
mod source_pose;
pub use source_pose::SourcePoseJob;

use crate::arena::{Arena, ArenaPlan};
use crate::blob::{Blob, RotationsView, SourceSkeleton, MAX_JOINTS};
use crate::error::Error;
use crate::pose::align;
use crate::restore::segments::{bridging_net, next_frame, smoothstep, SegmentWalk};
use crate::restore::warp::EndBend;
use crate::restore::RestoreOptions;
use crate::search::plan::PathPlan;
use crate::search::pose_search::check_pose;
use quat::Quat;

/// Turns one path into `frames` frames of source-skeleton rotations and root translations.
pub struct RotationRestoreJob<'b, 'q, 'o> {
    /// The database (must have the `rotations` section).
    pub blob: &'b Blob<'b>,
    /// The path (from completion or prediction).
    pub plan: &'q PathPlan,
    /// The canonical start pose given to the position restore (places the first segment;
    /// the root translation meets its root joint).
    pub start: &'q [[f32; 3]],
    /// The canonical end pose given to the position restore, if any: the root translation
    /// meets its root joint up to the same floor transform.
    pub end: Option<&'q [[f32; 3]]>,
    /// Local rotations (source skeleton, root global) the motion must start with.
    pub start_rotations: Option<&'q [Quat]>,
    /// Local rotations it must end with (the root up to its heading).
    pub end_rotations: Option<&'q [Quat]>,
    /// Options (`blend` is used; smoothing applies to positions only).
    pub options: RestoreOptions,
    /// `frames * source joints` local rotations, frame-major.
    pub out_rotations: &'o mut [Quat],
    /// `frames * slots` translations, metres, frame-major (at least 2 frames): slot 0 the
    /// root's, slot `1 + i` animated joint `i`'s local one (`RotationsView::translation_slots`).
    pub out_translations: &'o mut [[f32; 3]],
}

#[inline]
fn at(i: usize, j: usize, q: usize) -> usize {
    i.saturating_mul(j).saturating_add(q)
}

/// One step of forward kinematics on the source skeleton: joint `j`'s global rotation and
/// position from its parent's (`parent`) and its local rotation. The bone is `j`'s animated
/// translation (slot `1 + i` of `tr`) when it has one, else its rest offset in set `set`.
/// `SourcePoseJob` walks the whole skeleton with it, the foot lock one leg chain.
fn fk_step(
    sk: &SourceSkeleton,
    set: usize,
    j: usize,
    parent: (Quat, [f32; 3]),
    local: Quat,
    tr: &[[f32; 3]],
) -> Option<(Quat, [f32; 3])> {
    let offset = match sk.animated_slot(j) {
        Some(k) => *tr.get(k.checked_add(1)?)?,
        None => sk.offset_in(set, j)?,
    };
    let (gp, pp) = parent;
    let d = quat::rotate(gp, offset);
    Some((
        quat::normalize(quat::mul(gp, local)),
        [pp[0] + d[0], pp[1] + d[1], pp[2] + d[2]],
    ))
}

fn check_rotations(r: &[Quat], joints: usize) -> Result<(), Error> {
    if r.len() != joints {
        return Err(Error::BadPose {
            what: "rotation count differs from the source skeleton",
        });
    }
    if r.iter()
        .any(|q| q.iter().any(|v| !v.is_finite()) || quat::dot(*q, *q) < 1e-6)
    {
        return Err(Error::BadPose {
            what: "rotation not finite or zero",
        });
    }
    Ok(())
}

/// A database frame's rotations after a floor transform (only the root turns).
fn frame_rotations(
    rot: &RotationsView,
    f: usize,
    yaw: Quat,
    out: &mut [Quat; MAX_JOINTS],
) -> Result<(), Error> {
    rot.frame(f, out)
        .ok_or(Error::BadOption { what: "frame" })?;
    if let Some(r) = out.get_mut(0) {
        *r = quat::normalize(quat::mul(yaw, *r));
    }
    Ok(())
}

impl RotationRestoreJob<'_, '_, '_> {
    fn rotations(&self) -> Result<&RotationsView<'_>, Error> {
        self.blob.rotations().ok_or(Error::BadOption {
            what: "blob has no rotations section (build with --rotations)",
        })
    }

    /// Checks the inputs.
    pub fn validate(&self) -> Result<(), Error> {
        let rot = self.rotations()?;
        let s = rot.joints();
        check_pose(self.blob, self.start)?;
        if let Some(e) = self.end {
            check_pose(self.blob, e)?;
        }
        let slots = rot.translation_slots();
        let frames = self.out_translations.len().checked_div(slots).unwrap_or(0);
        let needed = frames.saturating_mul(s);
        if frames < 2
            || self.out_rotations.len() != needed
            || self.out_translations.len() != frames.saturating_mul(slots)
        {
            return Err(Error::OutputTooSmall {
                needed: needed.max(s.saturating_mul(2)),
                given: self.out_rotations.len(),
            });
        }
        for r in [self.start_rotations, self.end_rotations]
            .into_iter()
            .flatten()
        {
            check_rotations(r, s)?;
        }
        if self.plan.count == 0 || self.plan.count as usize > self.plan.segments.len() {
            return Err(Error::BadOption {
                what: "path has no segments",
            });
        }
        for seg in self.plan.segments() {
            if seg.is_empty() || seg.last as usize >= self.blob.frames() {
                return Err(Error::BadOption {
                    what: "path segment outside the database",
                });
            }
        }
        self.options.check(self.blob)
    }

    /// Arena bytes a rotation restore of a path of `natural` frames into `frames` frames
    /// needs.
    pub fn arena_bytes(blob: &Blob, natural: usize, frames: usize) -> usize {
        let s = blob.rotations().map_or(0, |r| r.joints());
        let slots = blob.rotations().map_or(1, |r| r.translation_slots());
        let mut p = ArenaPlan::default();
        p.take::<Quat>(natural.saturating_mul(s));
        p.take::<[f32; 3]>(natural.saturating_mul(slots));
        if !blob.legs().is_empty() {
            // Foot locking: a leg's hip, knee and ankle per frame, and the lock's scratch.
            p.take::<[f32; 3]>(frames.saturating_mul(3));
            p.take::<[f32; 3]>(frames);
        }
        p.bytes()
    }

    /// Writes the rotations and root translations.
    pub fn run(self, arena: &mut Arena) -> Result<(), Error> {
        self.validate()?;
        let blob = self.blob;
        let rot = self.rotations()?;
        let s = rot.joints();
        let j = blob.joints();
        let slots = rot.translation_slots();
        let frames = self.out_translations.len().checked_div(slots).unwrap_or(0);
        let natural = self.plan.frames() as usize;
        // Prediction (no end pose) keeps the start's rotation differences below the root
        // for the whole motion, as the position restore keeps its root-relative offset;
        // the root and the joints above it (whose rotations turn the whole body) fade.
        let mut carry = [false; MAX_JOINTS];
        if self.end.is_none() {
            for c in carry.iter_mut().take(s) {
                *c = true;
            }
            let sk = rot.skeleton();
            let (a, b) = sk.canonical_source(0).unwrap_or((0, 0));
            for top in [a, b] {
                let mut q = Some(top);
                // At most `s` steps up: a validated hierarchy has no cycles, but stay bounded.
                for _ in 0..s {
                    let Some(at) = q else { break };
                    if let Some(c) = carry.get_mut(at) {
                        *c = false;
                    }
                    q = sk.parent(at);
                }
            }
        }
        let clip = arena.take::<Quat>(natural.saturating_mul(s))?;
        let clip_tr = arena.take::<[f32; 3]>(natural.saturating_mul(slots))?;
        let blend = (self.options.blend as usize).max(1);

        // 1 + 2: concatenate, every segment placed by the walk the position restore uses.
        let net = bridging_net(blob, self.options.transition);
        let mut walk = SegmentWalk::new(blob, self.plan, self.start, blend, net);
        let mut pose = [[0.0f32; 3]; MAX_JOINTS];
        let mut next_rot = [quat::IDENTITY; MAX_JOINTS];
        let mut qs = [quat::IDENTITY; MAX_JOINTS];
        let mut arrived = [[0.0f32; 3]; MAX_JOINTS];
        // Where the canonical root joint starts (the first segment has no offset).
        let mut first_root = [0.0f32; 3];
        let mut k = 0usize;
        for (i, seg) in self.plan.segments().iter().enumerate() {
            let placed = walk.place(i, seg)?;
            let transform = placed.transform;
            if i == 0 {
                blob.pose(seg.first as usize, &mut pose)
                    .ok_or(Error::BadOption { what: "frame" })?;
                first_root = transform.apply(pose.first().copied().unwrap_or([0.0; 3]));
            }
            let yaw = quat::yaw(transform.yaw.angle());
            // The rotation residual at the junction (identity for the first segment). It
            // is blended at every jump, also where the network fills the positions: the
            // network makes positions, not rotations.
            let mut d = [quat::IDENTITY; MAX_JOINTS];
            if i != 0 {
                frame_rotations(rot, seg.first as usize, yaw, &mut qs)?;
                for ((dq, t), f) in d.iter_mut().zip(&next_rot).zip(&qs).take(s) {
                    *dq = quat::delta(*t, *f);
                }
            }
            let o = placed.residual.first().copied().unwrap_or([0.0; 3]);
            for (m, f) in (seg.first..=seg.last).enumerate() {
                let f = f as usize;
                frame_rotations(rot, f, yaw, &mut qs)?;
                let fade = placed.fade(m);
                for (q, (r, dq)) in qs.iter().zip(&d).take(s).enumerate() {
                    if let Some(c) = clip.get_mut(at(k, s, q)) {
                        *c = quat::normalize(quat::mul(quat::scale(*dq, fade), *r));
                    }
                }
                let root = rot.root(f).ok_or(Error::BadOption { what: "frame" })?;
                let a = transform.apply(root);
                if let Some(c) = clip_tr.get_mut(at(k, slots, 0)) {
                    *c = [a[0] + o[0] * fade, a[1] + o[1] * fade, a[2] + o[2] * fade];
                }
                for slot in 1..slots {
                    let t = rot
                        .translation(f, slot)
                        .ok_or(Error::BadOption { what: "frame" })?;
                    if let Some(c) = clip_tr.get_mut(at(k, slots, slot)) {
                        *c = t;
                    }
                }
                k = k.saturating_add(1);
            }
            // The last frame shown, as the position restore has it before smoothing.
            blob.pose(seg.last as usize, &mut pose)
                .ok_or(Error::BadOption { what: "frame" })?;
            let shown = seg.len().saturating_sub(1) as usize;
            for (q, (n, p)) in arrived.iter_mut().zip(&pose).take(j).enumerate() {
                *n = placed.place(*p, q, shown);
            }
            // Where the next segment starts: the frame this take would show next.
            walk.advance(seg, &placed)?;
            let fade = placed.fade(seg.len() as usize);
            frame_rotations(rot, next_frame(blob, seg), yaw, &mut qs)?;
            for ((n, r), dq) in next_rot.iter_mut().zip(&qs).zip(&d).take(s) {
                *n = quat::normalize(quat::mul(quat::scale(*dq, fade), *r));
            }
        }

        // 3: retime (slerp in time).
        let last_src = natural.saturating_sub(1);
        let step = last_src as f32 / frames.saturating_sub(1).max(1) as f32;
        for i in 0..frames {
            let t = i as f32 * step;
            let a = (libm::floorf(t) as usize).min(last_src);
            let b = a.saturating_add(1).min(last_src);
            let w = t - a as f32;
            for q in 0..s {
                let (Some(qa), Some(qb)) = (clip.get(at(a, s, q)), clip.get(at(b, s, q))) else {
                    continue;
                };
                if let Some(o) = self.out_rotations.get_mut(at(i, s, q)) {
                    *o = quat::slerp(*qa, *qb, w);
                }
            }
            for slot in 0..slots {
                if let (Some(ra), Some(rb), Some(o)) = (
                    clip_tr.get(at(a, slots, slot)),
                    clip_tr.get(at(b, slots, slot)),
                    self.out_translations.get_mut(at(i, slots, slot)),
                ) {
                    *o = [
                        ra[0] + (rb[0] - ra[0]) * w,
                        ra[1] + (rb[1] - ra[1]) * w,
                        ra[2] + (rb[2] - ra[2]) * w,
                    ];
                }
            }
        }

        // 4: meet the start and end: the root translation as the position restore meets
        // the poses' root joint, the rotations when given.
        let fade_len = blend.min(frames / 2).max(1);
        let last = frames.saturating_sub(1);
        // Canonical root joint against canonical root joint (the source root may be
        // another joint, e.g. Bandai Namco's `joint_Root` under the canonical `Hips`).
        let s0 = self.start.first().copied().unwrap_or(first_root);
        let start_shift = [
            s0[0] - first_root[0],
            s0[1] - first_root[1],
            s0[2] - first_root[2],
        ];
        let mut end_shift = [0.0f32; 3];
        // The floor transform that places the end pose where the motion arrives.
        let mut end_turn: Option<Quat> = None;
        if let (true, Some(e)) = (self.options.place_end, self.end) {
            // Bent onto the end pose as the position restore bends its frames (`warp.rs`),
            // here on the root's translation and rotation, which carry the whole body.
            let root_at = |i: usize| {
                self.out_translations
                    .get(at(i, slots, 0))
                    .copied()
                    .unwrap_or([0.0; 3])
            };
            let got = arrived.get(..j).unwrap_or(&[]);
            let bend = EndBend::new(frames, root_at, got, e, root_at(last));
            let mut walk = bend.walk();
            let mut map = None;
            for i in 0..frames {
                let Some(r) = self.out_translations.get_mut(at(i, slots, 0)) else {
                    continue;
                };
                let m = walk.step(i, *r);
                *r = m.apply(*r);
                if let Some(q) = self.out_rotations.get_mut(at(i, s, 0)) {
                    *q = quat::normalize(quat::mul(quat::yaw(bend.turn(i)), *q));
                }
                map = Some(m);
            }
            // The end pose is now met as given: what is left is its posture.
            end_turn = Some(quat::IDENTITY);
            let at_end = got.first().copied().unwrap_or([0.0; 3]);
            let at_end = map.map_or(at_end, |m| m.apply(at_end));
            let want = e.first().copied().unwrap_or(at_end);
            end_shift = [
                want[0] - at_end[0],
                want[1] - at_end[1],
                want[2] - at_end[2],
            ];
        } else if let Some(e) = self.end {
            let got = arrived.get(..j).unwrap_or(&[]);
            let t = align(e, got);
            end_turn = Some(quat::yaw(t.yaw.angle()));
            let placed = t.apply(e.first().copied().unwrap_or([0.0; 3]));
            let at_end = got.first().copied().unwrap_or(placed);
            end_shift = [
                placed[0] - at_end[0],
                placed[1] - at_end[1],
                placed[2] - at_end[2],
            ];
        }
        let roots = self.out_translations.iter_mut().step_by(slots.max(1));
        for (i, r) in roots.enumerate() {
            let ws = 1.0 - smoothstep(i as f32 / fade_len as f32);
            let we = if self.end.is_some() {
                1.0 - smoothstep(last.saturating_sub(i) as f32 / fade_len as f32)
            } else {
                0.0
            };
            for ((v, a), b) in r.iter_mut().zip(start_shift).zip(end_shift) {
                *v += a * ws + b * we;
            }
        }
        let mut ds = [quat::IDENTITY; MAX_JOINTS];
        let mut de = [quat::IDENTITY; MAX_JOINTS];
        if let Some(st) = self.start_rotations {
            let first = self.out_rotations.get(..s).unwrap_or(&[]);
            for ((d, t), f) in ds.iter_mut().zip(st).zip(first) {
                *d = quat::delta(*t, *f);
            }
        }
        if let Some(en) = self.end_rotations {
            let arrived = self
                .out_rotations
                .get(at(last, s, 0)..at(frames, s, 0))
                .unwrap_or(&[]);
            for (q, ((d, t), f)) in de.iter_mut().zip(en).zip(arrived).enumerate() {
                let t = if q == 0 {
                    // The end is met up to a floor transform: the one that places the end
                    // pose (without an end pose, the one that keeps the arrived heading).
                    let turn = end_turn
                        .unwrap_or_else(|| quat::yaw(quat::heading(*f) - quat::heading(*t)));
                    quat::normalize(quat::mul(turn, *t))
                } else {
                    *t
                };
                *d = quat::delta(t, *f);
            }
        }
        if self.start_rotations.is_some() || self.end_rotations.is_some() {
            for i in 0..frames {
                let ws = if self.start_rotations.is_some() {
                    1.0 - smoothstep(i as f32 / fade_len as f32)
                } else {
                    0.0
                };
                let we = if self.end_rotations.is_some() {
                    1.0 - smoothstep(last.saturating_sub(i) as f32 / fade_len as f32)
                } else {
                    0.0
                };
                let frame = self
                    .out_rotations
                    .get_mut(at(i, s, 0)..at(i.saturating_add(1), s, 0))
                    .unwrap_or(&mut []);
                for (((r, a), b), c) in frame.iter_mut().zip(&ds).zip(&de).zip(&carry) {
                    let ws = if *c { 1.0 } else { ws };
                    let moved = quat::mul(quat::scale(*a, ws), quat::mul(quat::scale(*b, we), *r));
                    *r = quat::normalize(moved);
                }
            }
        }

        // 5: foot locking on FK of the rotations.
        let lock =
            self.options.foot_lock && self.options.foot_lock_rotations && !blob.legs().is_empty();
        if let (true, Some(rot)) = (lock, blob.rotations()) {
            let points = arena.take::<[f32; 3]>(frames.saturating_mul(3))?;
            let corr = arena.take::<[f32; 3]>(frames)?;
            let first = self.plan.segments().first().map_or(0, |seg| seg.first);
            let set = blob.rest_offset_set(first).unwrap_or(0);
            let p = crate::restore::feet::LockParams {
                knee_rate: self.options.knee_rate.min(feet::KNEE_RATE),
                ..self.options.lock_params(blob.fps())
            };
            feet::lock_rotations(
                blob.legs(),
                rot,
                set,
                self.out_rotations,
                self.out_translations,
                frames,
                &p,
                points,
                corr,
            );
        }
        Ok(())
    }
}
