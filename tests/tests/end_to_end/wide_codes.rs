//! Pose-search codes wider than 64 bits: a 96-bit index on the bundled CMU takes (two `u64`
//! words per member) ranks like brute force, its Hamming distances are per-bit counts, and
//! inconsistent code sections are errors, never panics.

use mograph::index::IndexOptions;
use mograph::pipeline::{self, BuildOptions};
use mograph_runtime::blob::{code_mask, hamming, Code, Header, SectionKind, MAX_CODE_WORDS};
use mograph_runtime::search::{PoseMatch, PoseSearchJob, SearchMode};
use mograph_runtime::{Arena, Blob, BlobError};
use mograph_tests::{section, section_mut, split};
use std::path::PathBuf;

/// [`mograph_tests::reassemble`]; every header edit here fits before the payload.
fn reassemble(bytes: &[u8], header: Header, payload_start: usize) -> Vec<u8> {
    mograph_tests::reassemble(bytes, header, payload_start).expect("header fits")
}

/// The bundled takes except the held-out one, at 15 fps, with a `bits`-bit index.
fn build(bits: usize) -> Vec<u8> {
    let inputs: Vec<PathBuf> = std::fs::read_dir(mograph_tests::bundled())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.extension().is_some_and(|e| e == "bvh") && !p.ends_with(mograph_tests::HELD_OUT)
        })
        .collect();
    let opts = BuildOptions {
        fps: Some(15.0),
        index: Some(IndexOptions {
            clusters: 8,
            code_bits: bits,
            ..Default::default()
        }),
        ..Default::default()
    };
    pipeline::build(&inputs, &opts).unwrap().blob
}

fn blob96() -> &'static [u8] {
    static B: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    B.get_or_init(|| build(96))
}

/// Bit `b` of a code, one bit at a time.
fn bit(c: &Code, b: usize) -> bool {
    (c[b / 64] >> (b % 64)) & 1 == 1
}

/// Mean recall@10 of hashed search against exact search over held-out query poses.
fn recall_at_10(blob: &Blob, queries: &[&[[f32; 3]]], mode: SearchMode) -> f64 {
    let mut arena = vec![0u8; PoseSearchJob::arena_bytes(mode)];
    let mut total = 0.0;
    for q in queries {
        let mut exact = [PoseMatch::default(); 10];
        let mut hashed = [PoseMatch::default(); 10];
        let n = PoseSearchJob {
            blob,
            pose: q,
            mode: SearchMode::Exact,
            out: &mut exact,
        }
        .run(&mut Arena::new(&mut arena))
        .unwrap();
        let m = PoseSearchJob {
            blob,
            pose: q,
            mode,
            out: &mut hashed,
        }
        .run(&mut Arena::new(&mut arena))
        .unwrap();
        assert_eq!((n, m), (10, 10));
        let hits = exact
            .iter()
            .filter(|e| hashed.iter().any(|h| h.frame == e.frame))
            .count();
        total += hits as f64 / 10.0;
    }
    total / queries.len() as f64
}

#[test]
fn ninety_six_bit_index_ranks_like_brute_force() {
    let bytes = blob96();
    let blob = Blob::open(bytes).unwrap();
    assert_eq!(blob.header().code_bits, 96);
    let ix = blob.index().unwrap();
    assert_eq!(ix.words, 2);
    assert_eq!(ix.codes.len(), 2 * blob.frames());

    // The second word carries bits 64..96 and nothing above them.
    let codes: Vec<Code> = ix.codes_in(0, blob.frames()).collect();
    assert_eq!(codes.len(), blob.frames());
    let high_set = codes.iter().filter(|c| c[1] != 0).count();
    assert!(
        high_set > blob.frames() / 2,
        "{high_set} of {} codes use bits 64..96",
        blob.frames()
    );
    assert!(codes.iter().all(|c| c[1] >> 32 == 0));
    // Every bit position is used by some member and left clear by another.
    for b in 0..96 {
        let ones = codes.iter().filter(|c| bit(c, b)).count();
        assert!(ones > 0 && ones < codes.len(), "bit {b}: {ones} ones");
    }

    // Hamming over two words is the per-bit count.
    for (i, a) in codes.iter().enumerate().step_by(7) {
        let b = &codes[(i * 31 + 5) % codes.len()];
        let naive = (0..96).filter(|&k| bit(a, k) != bit(b, k)).count();
        assert_eq!(hamming(a, b) as usize, naive);
    }
    assert_eq!(MAX_CODE_WORDS, 2);

    // Hashed search on held-out poses finds most of brute force's top 10, as the 48-bit
    // index does.
    let (take, j) = mograph_tests::held_out_take();
    let frames = take.len() / j;
    let queries: Vec<&[[f32; 3]]> = (0..60)
        .map(|i| {
            let f = i * frames / 60;
            &take[f * j..(f + 1) * j]
        })
        .collect();
    let b48 = build(48);
    let blob48 = Blob::open(&b48).unwrap();
    let r96 = recall_at_10(&blob, &queries, SearchMode::DEFAULT_HASHED);
    let r48 = recall_at_10(&blob48, &queries, SearchMode::DEFAULT_HASHED);
    println!("recall@10 (3 probes, 512 re-ranked): 96 bits {r96:.3}, 48 bits {r48:.3}");
    assert!(r96 > 0.8, "96-bit recall@10 {r96}");
    assert!(r96 + 0.1 > r48, "96 bits {r96} vs 48 bits {r48}");
    // One probe and only 20 re-ranked: the Hamming ranking itself has to pick them.
    let tight = SearchMode::Hashed {
        probes: 1,
        rerank: 20,
    };
    let t96 = recall_at_10(&blob, &queries, tight);
    let t48 = recall_at_10(&blob48, &queries, tight);
    println!("recall@10 (1 probe, 20 re-ranked): 96 bits {t96:.3}, 48 bits {t48:.3}");
    // Measured 0.735 and 0.605: the second word's bits help the ranking.
    assert!(t96 > 0.6, "96-bit recall@10 with 20 re-ranked {t96}");
    assert!(t96 + 0.05 > t48, "96 bits {t96} vs 48 bits {t48}");
}

#[test]
fn inconsistent_code_sections_are_errors() {
    let bytes = blob96();
    let (h, start) = split(bytes);
    assert!(Blob::open(&reassemble(bytes, h.clone(), start)).is_ok());
    let codes = section(&h, SectionKind::CLUSTER_CODES);
    let with_bits = |bits: u8| {
        let mut h2 = h.clone();
        h2.code_bits = bits;
        Blob::open(&reassemble(bytes, h2, start)).err()
    };
    // Out of range.
    for bits in [0u8, 129, 200, 255] {
        assert_eq!(
            with_bits(bits),
            Some(BlobError::Count { what: "code_bits" }),
            "{bits} bits"
        );
    }
    // One word per member claimed, two stored.
    for bits in [1u8, 48, 64] {
        assert_eq!(
            with_bits(bits),
            Some(BlobError::SectionLength {
                kind: SectionKind::CLUSTER_CODES,
                expected: codes.len as u64 / 2,
                found: codes.len,
            }),
            "{bits} bits"
        );
    }
    // Two words, but a projection per bit that is not there.
    for bits in [65u8, 95, 97, 128] {
        assert!(
            matches!(
                with_bits(bits),
                Some(BlobError::SectionLength {
                    kind: SectionKind::ITQ_PROJ,
                    ..
                })
            ),
            "{bits} bits"
        );
    }
    // The code section a word short, a member short, or missing.
    for cut in [8u32, 16, codes.len] {
        let mut h2 = h.clone();
        let s = section_mut(&mut h2, SectionKind::CLUSTER_CODES);
        s.len -= cut;
        assert!(
            matches!(
                Blob::open(&reassemble(bytes, h2, start)),
                Err(BlobError::SectionLength {
                    kind: SectionKind::CLUSTER_CODES,
                    ..
                })
            ),
            "{cut} bytes cut"
        );
    }
    // Missing: listed under a kind no reader looks for (a header of the same length, so
    // the payload still starts where its checksum says; dropping the entry can move the
    // aligned payload start).
    let mut h2 = h.clone();
    for s in h2.sections.iter_mut() {
        if s.kind == SectionKind::CLUSTER_CODES {
            s.kind = SectionKind(99);
        }
    }
    assert_eq!(
        Blob::open(&reassemble(bytes, h2, start)).err(),
        Some(BlobError::MissingSection {
            kind: SectionKind::CLUSTER_CODES
        })
    );
    // A bit past code_bits set in some member's high word: bits 96..128 must stay 0.
    let mask = code_mask(96);
    assert_eq!(mask, [u64::MAX, u32::MAX as u64]);
    for (member, b) in [(0usize, 96u32), (3, 127), (100, 100)] {
        let mut edited = bytes.to_vec();
        let at = codes.offset as usize + member * 16 + 8;
        let mut hi = u64::from_le_bytes(edited[at..at + 8].try_into().unwrap());
        hi |= 1 << (b - 64);
        edited[at..at + 8].copy_from_slice(&hi.to_le_bytes());
        assert_eq!(
            Blob::open(&reassemble(&edited, h.clone(), start)).err(),
            Some(BlobError::Invalid {
                kind: SectionKind::CLUSTER_CODES,
                index: member as u32,
                what: "code sets bits past code_bits",
            }),
            "member {member}, bit {b}"
        );
        // Bits below code_bits are anyone's: still a valid blob.
        let mut ok = bytes.to_vec();
        let mut hi = u64::from_le_bytes(ok[at..at + 8].try_into().unwrap());
        hi ^= 1 << (b - 64 - 32);
        ok[at..at + 8].copy_from_slice(&hi.to_le_bytes());
        assert!(Blob::open(&reassemble(&ok, h.clone(), start)).is_ok());
    }
}
