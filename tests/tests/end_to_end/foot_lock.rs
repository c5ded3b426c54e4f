//! Foot locking end to end: the builder stores the leg chains, a corrupt `leg_chains`
//! section is an error, a blob without one locks nothing, and on real completions the
//! lock holds planted feet (less foot skating) while the start and end poses stay exact,
//! bone lengths stay within 1% and knees turn not much faster than unlocked.

use mograph::eval::metrics::foot_skating;
use mograph_runtime::blob::SectionKind;
use mograph_runtime::restore::{RestoreJob, RestoreOptions};
use mograph_runtime::search::PathPlan;
use mograph_runtime::{Arena, Blob, BlobError};
use mograph_tests::{dist, exact_completions, graph_without_held_out, held_out_take};
use mograph_tests::{knee_flips, knee_speeds, quantile};
use mograph_tests::{reassemble, section, section_mut, split};

/// The exact-search completions the tests restore (see [`exact_completions`]).
fn completions(blob: &Blob, start: &[[f32; 3]], end: &[[f32; 3]], frames: u32) -> Vec<PathPlan> {
    exact_completions(blob, start, end, frames, 6)
}

fn restore(
    blob: &Blob,
    plan: &PathPlan,
    start: &[[f32; 3]],
    end: &[[f32; 3]],
    frames: usize,
    options: RestoreOptions,
) -> Vec<[f32; 3]> {
    let mut out = vec![[0.0f32; 3]; frames * blob.joints()];
    let mut buf = vec![0u8; RestoreJob::arena_bytes(blob, plan.frames() as usize, frames)];
    RestoreJob {
        blob,
        plan,
        start,
        end: Some(end),
        options,
        out: &mut out,
    }
    .run(&mut Arena::new(&mut buf))
    .unwrap();
    out
}

#[test]
fn the_builder_stores_both_legs_of_the_canonical_skeleton() {
    let bytes = graph_without_held_out();
    let blob = Blob::open(&bytes).unwrap();
    let legs: Vec<_> = blob.legs().iter().collect();
    assert_eq!(legs.len(), 2);
    let chains: Vec<_> = legs.iter().map(|l| (l.hip, l.knee, l.ankle)).collect();
    assert_eq!(chains, vec![(1, 2, 3), (4, 5, 6)]);
    for l in &legs {
        assert!(l.rest_height.is_finite() && (0.0..0.3).contains(&l.rest_height));
    }
}

#[test]
fn corrupt_leg_chains_are_errors_and_a_blob_without_them_locks_nothing() {
    let bytes = graph_without_held_out();
    let (h, start) = split(&bytes);
    let sec = section(&h, SectionKind::LEG_CHAINS);
    let at = sec.offset as usize;
    // A knee that is not the ankle's parent, a joint past the end, a NaN rest height, a
    // reserved field set: each is an error naming the section.
    let edits: [(usize, &[u8]); 4] = [
        (2, &[9, 0]),
        (4, &[0xff, 0x7f]),
        (8, &f32::NAN.to_le_bytes()),
        (6, &[1, 0]),
    ];
    for (off, v) in edits {
        let mut b = bytes.clone();
        b[at + off..at + off + v.len()].copy_from_slice(v);
        let fixed = reassemble(&b, h.clone(), start).unwrap();
        assert!(
            matches!(
                Blob::open(&fixed),
                Err(BlobError::Invalid {
                    kind: SectionKind::LEG_CHAINS,
                    ..
                })
            ),
            "edit at {off}"
        );
    }
    // A length that is not whole records.
    let mut h2 = h.clone();
    section_mut(&mut h2, SectionKind::LEG_CHAINS).len -= 1;
    assert!(Blob::open(&reassemble(&bytes, h2, start).unwrap()).is_err());
    // Every byte set to hostile values: an error or a blob that restores without panic.
    let (take, j) = held_out_take();
    let (a, e) = (&take[100 * j..101 * j], &take[250 * j..251 * j]);
    let plan = completions(&Blob::open(&bytes).unwrap(), a, e, 151)[0];
    for off in 0..sec.len as usize {
        for v in [0u8, 0xff, 0x7f, 0x80, 3] {
            let mut b = bytes.clone();
            b[at + off] = v;
            let fixed = reassemble(&b, h.clone(), start).unwrap();
            if let Ok(blob) = Blob::open(&fixed) {
                let out = restore(&blob, &plan, a, e, 151, RestoreOptions::default());
                assert!(out.iter().flatten().all(|v| v.is_finite()));
            }
        }
    }
    // Without the section (listed under a kind nobody reads): no legs, and foot locking
    // on gives the same frames as off.
    let mut h3 = h.clone();
    for s in h3.sections.iter_mut() {
        // The slide prefixes go with the legs.
        if s.kind == SectionKind::LEG_CHAINS || s.kind == SectionKind::NODE_SLIDE {
            s.kind = SectionKind(99 + s.kind.0);
        }
    }
    let stripped = reassemble(&bytes, h3, start).unwrap();
    let blob = Blob::open(&stripped).unwrap();
    assert!(blob.legs().is_empty());
    let on = restore(&blob, &plan, a, e, 151, RestoreOptions::default());
    let off = restore(
        &blob,
        &plan,
        a,
        e,
        151,
        RestoreOptions {
            foot_lock: false,
            ..Default::default()
        },
    );
    assert_eq!(on, off);
}

#[test]
fn locked_completions_skate_less_and_keep_the_contract() {
    let bytes = graph_without_held_out();
    let blob = Blob::open(&bytes).unwrap();
    let (take, j) = held_out_take();
    let fps = blob.fps();
    let floor: Vec<f32> = blob.legs().iter().map(|l| l.rest_height).collect();
    let feet: Vec<usize> = blob.legs().iter().map(|l| l.ankle as usize).collect();
    let parents: Vec<Option<usize>> = (0..j).map(|q| blob.parent(q)).collect();
    let legs: Vec<(usize, usize, usize)> = blob
        .legs()
        .iter()
        .map(|l| (l.hip as usize, l.knee as usize, l.ankle as usize))
        .collect();
    let (mut skate_on, mut skate_off, mut n) = (0.0, 0.0, 0);
    let (mut flips_on, mut flips_off, mut leg_frames) = (0, 0, 0);
    let (mut knees_on, mut knees_off) = (Vec::new(), Vec::new());
    for (s, frames) in [(20usize, 150usize), (100, 240), (300, 300)] {
        let e = s + frames;
        if (e + 1) * j > take.len() {
            continue;
        }
        let (a, b) = (&take[s * j..(s + 1) * j], &take[e * j..(e + 1) * j]);
        for plan in completions(&blob, a, b, frames as u32) {
            let on = restore(&blob, &plan, a, b, frames, RestoreOptions::default());
            let off = restore(
                &blob,
                &plan,
                a,
                b,
                frames,
                RestoreOptions {
                    foot_lock: false,
                    ..Default::default()
                },
            );
            // Start exact, end exact up to the floor transform, as without the lock.
            assert_eq!(&on[..j], &off[..j]);
            assert_eq!(&on[(frames - 1) * j..], &off[(frames - 1) * j..]);
            for q in 0..j {
                assert!(dist(on[q], a[q]) < 1e-3);
            }
            // Bone lengths within 1% of the unlocked ones (which run from the start
            // pose's to the end pose's).
            for f in 0..frames {
                for (q, p) in parents.iter().enumerate() {
                    let Some(p) = *p else { continue };
                    let l_on = dist(on[f * j + q], on[f * j + p]);
                    let l_off = dist(off[f * j + q], off[f * j + p]);
                    assert!(
                        (l_on - l_off).abs() <= 0.01 * l_off + 1e-4,
                        "frame {f} joint {q}: {l_on} vs {l_off}"
                    );
                }
            }
            assert!(on.iter().flatten().all(|v| v.is_finite()));
            flips_on += knee_flips(&on, j, &legs);
            flips_off += knee_flips(&off, j, &legs);
            leg_frames += frames * legs.len();
            knee_speeds(&on, j, &legs, fps, &mut knees_on);
            knee_speeds(&off, j, &legs, fps, &mut knees_off);
            skate_on += foot_skating(&on, j, &feet, &floor, 0.025, fps);
            skate_off += foot_skating(&off, j, &feet, &floor, 0.025, fps);
            n += 1;
        }
    }
    assert!(n > 0);
    eprintln!(
        "foot skating over {n} completions: {:.4} m/s locked, {:.4} m/s unlocked",
        skate_on / n as f64,
        skate_off / n as f64
    );
    assert!(skate_on < skate_off, "{skate_on} vs {skate_off}");
    eprintln!("knee flips in {leg_frames} leg-frames: {flips_on} locked, {flips_off} unlocked");
    assert!(flips_on <= flips_off, "the lock folded a knee backwards");
    // The IK turns knees faster than the animation where it pulls a foot onto its lock,
    // but its knee-rate limit keeps the fastest turns near the animation's (without the
    // limit the 99.9th percentile was 1.5 times the unlocked one: 12.4 against 8.3).
    let (fast_on, fast_off) = (
        quantile(&mut knees_on, 0.999),
        quantile(&mut knees_off, 0.999),
    );
    eprintln!("knee speed, 99.9th percentile: {fast_on:.2} rad/s locked, {fast_off:.2} unlocked");
    assert!(fast_on <= 1.4 * fast_off, "{fast_on} vs {fast_off} rad/s");
}
