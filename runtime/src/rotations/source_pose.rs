//! The other way round: a pose of the source skeleton (what a character plays) to the
//! canonical joint positions the searches take.
//!
//! A game engine knows its character's pose as local joint rotations and a root
//! translation, not as the 17 canonical joint positions that [`CompletionJob`],
//! [`PredictionJob`] and [`PoseSearchJob`] compare. [`SourcePoseJob`] makes them the way
//! the builder made the database's: forward kinematics of the source skeleton on one of
//! the blob's rest-offset sets, then each canonical joint as the builder's table picked it
//! (one source joint, or the midpoint of two). On a database frame's own rotations it
//! gives that frame's positions (to the blob's quantization: under 2 mm on the bundled
//! takes). The same rotations can then be the rotation restore's `start_rotations`, so
//! the result starts on the character's pose exactly.
//!
//! [`CompletionJob`]: crate::search::CompletionJob
//! [`PredictionJob`]: crate::search::PredictionJob
//! [`PoseSearchJob`]: crate::search::PoseSearchJob

use super::quat::{self, Quat};
use super::{check_rotations, fk_step};
use crate::blob::{Blob, SourceSkeleton, MAX_JOINTS};
use crate::error::Error;
use crate::pose::MAX_COORD;
use crate::search::pose_search::check_pose;

/// Canonical joint positions of one source-skeleton pose.
pub struct SourcePoseJob<'b, 'q, 'o> {
    /// The database (must have the `rotations` section: built with `--rotations`).
    pub blob: &'b Blob<'b>,
    /// Local rotation of every source joint (`[w, x, y, z]`, the root's in the world),
    /// in the blob's source-joint order; normalized before use.
    pub rotations: &'q [Quat],
    /// Metres, Y up, on the blob's floor (`Blob::floor_height`): the root's translation,
    /// then the local translation of each joint the blob lists as animated
    /// (`RotationsView::translation_slots` in all), as the rotation restore writes them.
    pub translations: &'q [[f32; 3]],
    /// The rest offsets (bone lengths) to use: `RotationsView::take_offset_set` of a take
    /// whose performer is built like the character; 0 is the first take's.
    pub offset_set: usize,
    /// `blob.joints()` canonical joint positions (metres, Y up).
    pub out: &'o mut [[f32; 3]],
}

/// The blob's source skeleton, or why there is none.
fn skeleton<'s>(blob: &'s Blob<'_>) -> Result<&'s SourceSkeleton<'s>, Error> {
    blob.rotations()
        .map(|r| r.skeleton())
        .ok_or(Error::BadOption {
            what: "blob has no rotations section (build with --rotations)",
        })
}

impl SourcePoseJob<'_, '_, '_> {
    /// Checks the inputs.
    pub fn validate(&self) -> Result<(), Error> {
        let sk = skeleton(self.blob)?;
        check_rotations(self.rotations, sk.joints())?;
        let slots = self.blob.rotations().map_or(0, |r| r.translation_slots());
        if self.translations.len() != slots {
            return Err(Error::BadPose {
                what: "translation count differs from the blob's translation slots",
            });
        }
        if self
            .translations
            .iter()
            .flatten()
            .any(|v| !v.is_finite() || v.abs() > MAX_COORD)
        {
            return Err(Error::BadPose {
                what: "translations must be finite and within 1e6 m",
            });
        }
        if self.offset_set >= sk.offset_sets() {
            return Err(Error::BadOption {
                what: "offset_set past the blob's rest-offset sets",
            });
        }
        if self.out.len() != self.blob.joints() {
            return Err(Error::OutputTooSmall {
                needed: self.blob.joints(),
                given: self.out.len(),
            });
        }
        Ok(())
    }

    /// Writes the canonical positions into `out`: a pose every search accepts, or an error
    /// (a pose past 1e6 m is [`Error::BadPose`]). Needs no arena: two arrays of
    /// [`MAX_JOINTS`] on the stack.
    pub fn run(self) -> Result<(), Error> {
        self.validate()?;
        let sk = skeleton(self.blob)?;
        let bad = Error::BadOption {
            what: "source skeleton",
        };
        let mut global = [quat::IDENTITY; MAX_JOINTS];
        let mut pos = [[0.0f32; 3]; MAX_JOINTS];
        for j in 0..sk.joints() {
            let local = quat::normalize(*self.rotations.get(j).ok_or(bad)?);
            let (g, p) = match sk.parent(j) {
                // The blob guarantees parent < j, so the parent is already placed.
                Some(parent) => {
                    let placed = (
                        *global.get(parent).ok_or(bad)?,
                        *pos.get(parent).ok_or(bad)?,
                    );
                    fk_step(sk, self.offset_set, j, placed, local, self.translations).ok_or(bad)?
                }
                None => (local, *self.translations.first().ok_or(bad)?),
            };
            *global.get_mut(j).ok_or(bad)? = g;
            *pos.get_mut(j).ok_or(bad)? = p;
        }
        for (c, out) in self.out.iter_mut().enumerate() {
            let (a, b) = sk.canonical_source(c).ok_or(bad)?;
            let (pa, pb) = (*pos.get(a).ok_or(bad)?, *pos.get(b).ok_or(bad)?);
            *out = [
                (pa[0] + pb[0]) * 0.5,
                (pa[1] + pb[1]) * 0.5,
                (pa[2] + pb[2]) * 0.5,
            ];
        }
        // What comes out is always a pose the searches take (a root just inside the bound
        // with a long chain of bones could land outside it).
        check_pose(self.blob, self.out)
    }
}
