//! Property tests: hostile and corrupted blobs are errors, never panics or bad reads.

use mograph::blob::tiny_example;
use mograph_runtime::Blob;
use mograph_tests::{reassemble, section, section_mut, split};
use proptest::prelude::*;

/// Touches every accessor of an opened blob so a bad view would show up as a panic.
fn exercise(blob: &Blob) {
    let mut pose = [[0.0f32; 3]; 64];
    for f in 0..blob.frames() + 2 {
        let _ = blob.pose(f, &mut pose);
        let _ = blob.sequence_of_frame(f as u32);
    }
    for n in 0..blob.nodes() as u32 + 2 {
        let _ = blob.edges(n).count();
        let _ = blob.sequence_of_node(n);
        let _ = blob.node_frame(n);
    }
    for j in 0..blob.joints() + 2 {
        let _ = (blob.joint_name(j), blob.parent(j));
    }
    if let Some(r) = blob.rotations() {
        let sk = r.skeleton();
        for j in 0..r.joints() + 2 {
            let _ = (sk.name(j), sk.parent(j), sk.offset(j), sk.channel_count(j));
            for i in 0..8 {
                let _ = sk.channel(j, i);
            }
            let _ = sk.canonical_source(j);
            for set in 0..sk.offset_sets() + 2 {
                let _ = sk.offset_in(set, j);
            }
        }
        for t in 0..blob.sequence_count() + 2 {
            let _ = sk.take_offset_set(t);
        }
        let mut q = [[0.0f32; 4]; 64];
        for f in 0..blob.frames() + 2 {
            let _ = (r.root(f), r.frame(f, &mut q), r.rotation(f, 0));
            let _ = blob.rest_offset_set(f as u32);
            for k in 0..r.translation_slots() + 1 {
                let _ = r.translation(f, k);
            }
        }
        // A rotation restore over a jump between the two ends of the database.
        use mograph_runtime::search::{PathPlan, Segment};
        let n = blob.frames() as u32;
        if n >= 4 {
            let mut plan = PathPlan::default();
            plan.segments[0] = Segment {
                first: 0,
                last: n / 2 - 1,
            };
            plan.segments[1] = Segment {
                first: n / 2,
                last: n - 1,
            };
            plan.count = 2;
            let mut start = vec![[0.0f32; 3]; blob.joints()];
            let _ = blob.pose(0, &mut start);
            let mut rot = vec![[0.0f32; 4]; 12 * r.joints()];
            let mut tr = vec![[0.0f32; 3]; 12 * r.translation_slots()];
            let mut arena = vec![
                0u8;
                mograph_runtime::rotations::RotationRestoreJob::arena_bytes(
                    blob, n as usize, 12
                )
            ];
            let done = mograph_runtime::rotations::RotationRestoreJob {
                blob,
                plan: &plan,
                start: &start,
                end: Some(&start),
                start_rotations: None,
                end_rotations: None,
                options: Default::default(),
                out_rotations: &mut rot,
                out_translations: &mut tr,
            }
            .run(&mut mograph_runtime::Arena::new(&mut arena));
            if done.is_ok() {
                assert!(rot.iter().flatten().all(|v| v.is_finite()));
            }
        }
    }
}

#[test]
fn valid_blob_opens() {
    let b = tiny_example();
    let blob = Blob::open(&b).unwrap();
    assert!(blob.rotations().is_some());
    exercise(&blob);
}

/// Edits inside the rotation sections (checksums fixed up) are errors or valid views.
#[test]
fn corrupt_rotation_sections_are_errors() {
    use mograph_runtime::blob::SectionKind;
    let bytes = tiny_example();
    let (h, start) = split(&bytes);
    let skel = section(&h, SectionKind::SOURCE_SKELETON);
    let rot = section(&h, SectionKind::ROTATIONS);
    let mut rejected = 0;
    // Every byte of the skeleton section set to a few hostile values.
    for at in 0..skel.len as usize {
        for v in [0xffu8, 0x00, 0x7f, 0x40] {
            let mut b = bytes.clone();
            b[skel.offset as usize + at] = v;
            let fixed = reassemble(&b, h.clone(), start).unwrap();
            match Blob::open(&fixed) {
                Ok(blob) => exercise(&blob),
                Err(_) => rejected += 1,
            }
        }
    }
    assert!(rejected > 50, "only {rejected} edits rejected");
    // A root translation that is not finite.
    let mut b = bytes.clone();
    b[rot.offset as usize..rot.offset as usize + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    assert!(Blob::open(&reassemble(&b, h.clone(), start).unwrap()).is_err());
    // Sections cut short, or only one of the two present.
    for (kind, delta) in [
        (SectionKind::ROTATIONS, 6u32),
        (SectionKind::SOURCE_SKELETON, 1),
    ] {
        let mut h2 = h.clone();
        section_mut(&mut h2, kind).len -= delta;
        assert!(Blob::open(&reassemble(&bytes, h2, start).unwrap()).is_err());
        let mut h3 = h.clone();
        h3.sections.retain(|s| s.kind != kind);
        assert!(Blob::open(&reassemble(&bytes, h3, start).unwrap()).is_err());
    }
}

/// A floor height that is not finite or not one `f32` is an error; without the section the
/// blob opens with no floor.
#[test]
fn corrupt_floor_height_is_an_error() {
    use mograph_runtime::blob::SectionKind;
    use mograph_runtime::BlobError;
    let bytes = tiny_example();
    let (h, start) = split(&bytes);
    assert_eq!(Blob::open(&bytes).unwrap().floor_height(), Some(0.1));
    let floor = section(&h, SectionKind::FLOOR_HEIGHT);
    let at = floor.offset as usize;
    for bad in [f32::NAN, f32::INFINITY] {
        let mut b = bytes.clone();
        b[at..at + 4].copy_from_slice(&bad.to_le_bytes());
        let err = Blob::open(&reassemble(&b, h.clone(), start).unwrap()).err();
        assert!(
            matches!(
                err,
                Some(BlobError::Invalid {
                    kind: SectionKind::FLOOR_HEIGHT,
                    ..
                })
            ),
            "{bad}: {err:?}"
        );
    }
    let mut short = h.clone();
    section_mut(&mut short, SectionKind::FLOOR_HEIGHT).len = 3;
    assert!(Blob::open(&reassemble(&bytes, short, start).unwrap()).is_err());
    let mut none = h.clone();
    none.sections
        .retain(|s| s.kind != SectionKind::FLOOR_HEIGHT);
    let blob_bytes = reassemble(&bytes, none, start).unwrap();
    assert_eq!(Blob::open(&blob_bytes).unwrap().floor_height(), None);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        if let Ok(b) = Blob::open(&bytes) { exercise(&b) }
    }

    #[test]
    fn flipped_payload_bytes_with_fixed_checksum(flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8)) {
        let mut bytes = tiny_example();
        let (header, start) = split(&bytes);
        for (at, v) in flips {
            let i = start + at % (bytes.len() - start);
            bytes[i] ^= v | 1;
        }
        let fixed = reassemble(&bytes, header, start).unwrap();
        if let Ok(b) = Blob::open(&fixed) { exercise(&b) }
    }

    #[test]
    fn mutated_counts_and_section_table(
        which in 0usize..12, value in any::<u32>(), section in 0usize..32, small in -64i64..64
    ) {
        let bytes = tiny_example();
        let (mut h, start) = split(&bytes);
        let bump = |v: u32| if value % 2 == 0 { value } else { (v as i64 + small).clamp(0, u32::MAX as i64) as u32 };
        match which {
            0 => h.frames = bump(h.frames),
            1 => h.nodes = bump(h.nodes),
            2 => h.edges = bump(h.edges),
            3 => h.sequences = bump(h.sequences),
            4 => h.joints = bump(h.joints as u32) as u16,
            5 => h.stride = bump(h.stride as u32) as u16,
            6 => h.clusters = bump(h.clusters as u32) as u16,
            7 => h.code_bits = bump(h.code_bits as u32) as u8,
            8 => { let n = h.sections.len(); if let Some(s) = h.sections.get_mut(section % n) { s.offset = bump(s.offset) } }
            9 => { let n = h.sections.len(); if let Some(s) = h.sections.get_mut(section % n) { s.len = bump(s.len) } }
            10 => { let n = h.sections.len(); if let Some(s) = h.sections.get_mut(section % n) { s.kind.0 = bump(s.kind.0 as u32) as u16 } }
            _ => { h.fps = f32::from_bits(value); h.pose_scale = f32::from_bits(value.rotate_left(7)); }
        }
        if let Some(fixed) = reassemble(&bytes, h, start) {
            if let Ok(b) = Blob::open(&fixed) { exercise(&b) }
        }
    }
}
