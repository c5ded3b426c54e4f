//! The C ABI's rotation calls on a blob with rotations (CMU subject 131, bundled): the
//! result equals the runtime job's, and bad lengths are status codes.

use mograph::pipeline::{self, BuildOptions};
use mograph_capi::*;
use std::path::PathBuf;

fn blob_bytes() -> Vec<u8> {
    let data = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../data/cmu"));
    let inputs: Vec<PathBuf> = ["131_01.bvh", "131_03.bvh"]
        .iter()
        .map(|f| data.join(f))
        .collect();
    let opts = BuildOptions {
        fps: Some(30.0),
        index: None,
        rotations: Some(true),
        ..Default::default()
    };
    pipeline::build(&inputs, &opts).unwrap().blob
}

#[test]
fn rotations_through_the_c_abi() {
    let bytes = blob_bytes();
    let mut storage = MographBlobStorage {
        opaque: [0; MOGRAPH_BLOB_STORAGE_WORDS],
    };
    let mut h: *const MographBlob = std::ptr::null();
    let st = unsafe {
        mograph_blob_open(
            bytes.as_ptr(),
            bytes.len(),
            (&mut storage as *mut MographBlobStorage).cast(),
            std::mem::size_of::<MographBlobStorage>(),
            &mut h,
        )
    };
    assert_eq!(st, MographStatus::Ok);
    let s = unsafe { mograph_blob_source_joints(h) } as usize;
    let slots = unsafe { mograph_blob_translation_slots(h) } as usize;
    assert_eq!((s, slots), (31, 1));
    let mut parents = vec![0i32; s];
    let mut offsets = vec![0f32; 3 * s];
    let st = unsafe {
        mograph_blob_source_skeleton(h, parents.as_mut_ptr(), s, offsets.as_mut_ptr(), 3 * s)
    };
    assert_eq!(st, MographStatus::Ok);
    assert_eq!(parents[0], -1);
    // One performer: every take's rest offsets are the first take's.
    let mut rest = vec![0f32; 3 * s];
    let n = unsafe { mograph_blob_frames(h) };
    for f in [0, n - 1] {
        let st = unsafe { mograph_blob_rest_offsets(h, f, rest.as_mut_ptr(), 3 * s) };
        assert_eq!(st, MographStatus::Ok);
        assert_eq!(rest, offsets);
    }
    let st = unsafe { mograph_blob_rest_offsets(h, n, rest.as_mut_ptr(), 3 * s) };
    assert_eq!(st, MographStatus::OutOfRange);
    let st = unsafe { mograph_blob_rest_offsets(h, 0, rest.as_mut_ptr(), 3 * s - 3) };
    assert_eq!(st, MographStatus::OutputTooSmall);
    let st = unsafe { mograph_blob_rest_offsets(h, 0, std::ptr::null_mut(), 3 * s) };
    assert_eq!(st, MographStatus::NullPointer);
    assert!(parents[1..]
        .iter()
        .enumerate()
        .all(|(j, p)| (*p as usize) <= j));

    // A one-segment path: frames 100..=160 of the first take.
    let j = unsafe { mograph_blob_joints(h) } as usize;
    let mut start = vec![0f32; 3 * j];
    let mut end = vec![0f32; 3 * j];
    assert_eq!(
        unsafe { mograph_blob_pose(h, 100, start.as_mut_ptr(), 3 * j) },
        MographStatus::Ok
    );
    assert_eq!(
        unsafe { mograph_blob_pose(h, 160, end.as_mut_ptr(), 3 * j) },
        MographStatus::Ok
    );
    let mut path: MographPath = unsafe { std::mem::zeroed() };
    path.segments[0].first = 100;
    path.segments[0].last = 160;
    path.count = 1;
    let frames = 61;
    let need = unsafe { mograph_rotation_restore_arena_bytes(h, &path, frames as u32) };
    assert!(need > 0);
    let mut arena = vec![0u8; need];
    let mut rot = vec![0f32; frames * 4 * s];
    let mut tr = vec![0f32; frames * 3 * slots];
    let st = unsafe {
        mograph_restore_rotations(
            h,
            &path,
            start.as_ptr(),
            end.as_ptr(),
            3 * j,
            std::ptr::null(),
            std::ptr::null(),
            0,
            std::ptr::null(),
            arena.as_mut_ptr(),
            arena.len(),
            rot.as_mut_ptr(),
            rot.len(),
            tr.as_mut_ptr(),
            tr.len(),
        )
    };
    assert_eq!(st, MographStatus::Ok);
    // With no jump and the natural length, the rotations are the database's.
    let blob = mograph_runtime::Blob::open(&bytes).unwrap();
    let view = blob.rotations().unwrap();
    for f in 0..frames {
        for q in 1..s {
            let want = view.rotation(100 + f, q).unwrap();
            let got = &rot[(f * s + q) * 4..(f * s + q) * 4 + 4];
            let d: f32 = want.iter().zip(got).map(|(a, b)| a * b).sum();
            assert!(d.abs() > 1.0 - 1e-6, "frame {f} joint {q}");
        }
    }
    // A rotations buffer that is not whole quaternions is a status, not a crash.
    let st = unsafe {
        mograph_restore_rotations(
            h,
            &path,
            start.as_ptr(),
            end.as_ptr(),
            3 * j,
            std::ptr::null(),
            std::ptr::null(),
            0,
            std::ptr::null(),
            arena.as_mut_ptr(),
            arena.len(),
            rot.as_mut_ptr(),
            rot.len() - 1,
            tr.as_mut_ptr(),
            tr.len(),
        )
    };
    assert_eq!(st, MographStatus::BadLength);

    // A locked rotation restore with `options`: its status, and every value finite when
    // it ran.
    let mut locked_restore = |options: &MographRestoreOptions| {
        let mut locked = vec![0f32; rot.len()];
        let st = unsafe {
            mograph_restore_rotations(
                h,
                &path,
                start.as_ptr(),
                end.as_ptr(),
                3 * j,
                std::ptr::null(),
                std::ptr::null(),
                0,
                options,
                arena.as_mut_ptr(),
                arena.len(),
                locked.as_mut_ptr(),
                locked.len(),
                tr.as_mut_ptr(),
                tr.len(),
            )
        };
        if st == MographStatus::Ok {
            assert!(locked.iter().all(|v| v.is_finite()));
        }
        st
    };

    // The rotations' foot lock: 1 runs it, anything but 0 or 1 is refused.
    let mut options: MographRestoreOptions = unsafe { std::mem::zeroed() };
    unsafe { mograph_restore_options_default(&mut options) };
    assert_eq!(options.foot_lock_rotations, 0, "off by default");
    for (flag, want) in [(1, MographStatus::Ok), (2, MographStatus::BadOption)] {
        options.foot_lock_rotations = flag;
        assert_eq!(
            locked_restore(&options),
            want,
            "foot_lock_rotations = {flag}"
        );
    }

    // The lock's knee-rate limit: 2 rad/s by default, above 0 or infinite.
    unsafe { mograph_restore_options_default(&mut options) };
    assert_eq!(options.knee_rate, 2.0);
    options.foot_lock_rotations = 1;
    for (rate, want) in [
        (0.0, MographStatus::BadOption),
        (-1.0, MographStatus::BadOption),
        (f32::NAN, MographStatus::BadOption),
        (0.5, MographStatus::Ok),
        (f32::INFINITY, MographStatus::Ok),
    ] {
        options.knee_rate = rate;
        assert_eq!(locked_restore(&options), want, "knee_rate = {rate}");
    }

    // Ending where the end pose stands: off by default, 1 bends, anything else is refused.
    unsafe { mograph_restore_options_default(&mut options) };
    assert_eq!(options.place_end, 0, "off by default");
    for (flag, want) in [(1, MographStatus::Ok), (2, MographStatus::BadOption)] {
        options.place_end = flag;
        assert_eq!(locked_restore(&options), want, "place_end = {flag}");
    }
}
