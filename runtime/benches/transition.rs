//! One `TransitionNet::fill` (one transition clip) on a trained section.
//!
//! ```text
//! MOGRAPH_TRANSITION_NET=/work/nets/bn.mgtn cargo bench -p mograph-runtime --bench transition
//! ```
//! The section is the file `train_transitions --out` writes (default path `/work/nets/bn.mgtn`).
//! Without it the bench says so and measures nothing. Windows: held-out windows from
//! `train_transitions --save-windows` (`MOGRAPH_TRANSITION_WINDOWS`, default
//! `/work/nets/bn-windows.bin`), cycled one per iteration; without that file, a synthetic
//! walking-like window.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use mograph_runtime::transition::TransitionNet;
use mograph_runtime::Arena;

fn window(joints: usize, frames: usize) -> Vec<[f32; 3]> {
    let mut w = Vec::with_capacity(joints * frames);
    for t in 0..frames {
        let tf = t as f32;
        for j in 0..joints {
            let jf = j as f32;
            w.push([
                0.15 * (jf * 1.7).sin() + 0.02 * (0.4 * tf + jf).sin(),
                0.1 + 0.1 * jf,
                0.04 * tf + 0.05 * (jf * 0.9).cos(),
            ]);
        }
    }
    w
}

fn bench(c: &mut Criterion) {
    let path = std::env::var("MOGRAPH_TRANSITION_NET")
        .unwrap_or_else(|_| "/work/nets/bn.mgtn".to_string());
    let Ok(bytes) = std::fs::read(&path) else {
        eprintln!("{path}: no section to time (set MOGRAPH_TRANSITION_NET)");
        return;
    };
    let net = TransitionNet::parse(&bytes).expect("a valid transition section");
    let s = net.shape();
    let per = s.window() * s.joints;
    let wpath = std::env::var("MOGRAPH_TRANSITION_WINDOWS")
        .unwrap_or_else(|_| "/work/nets/bn-windows.bin".to_string());
    let real: Vec<[f32; 3]> = std::fs::read(&wpath)
        .map(|b| {
            b.chunks_exact(12)
                .map(|c| {
                    let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
                    [f(0), f(4), f(8)]
                })
                .collect()
        })
        .unwrap_or_default();
    let windows: Vec<&[[f32; 3]]> = if real.len() >= per {
        eprintln!("{wpath}: {} held-out windows", real.len() / per);
        real.chunks_exact(per).collect()
    } else {
        eprintln!("{wpath}: not found, timing a synthetic window");
        Vec::new()
    };
    let synthetic = window(s.joints, s.window());
    let windows = if windows.is_empty() {
        vec![&synthetic[..]]
    } else {
        windows
    };
    let mut buf = vec![0u8; net.arena_bytes()];
    eprintln!(
        "{path}: {} bytes, shape {s:?}, arena {} bytes",
        bytes.len(),
        net.arena_bytes()
    );
    let mut w = synthetic.clone();
    let mut next = 0usize;
    c.bench_function("transition fill (one clip)", |b| {
        b.iter(|| {
            w.copy_from_slice(windows[next % windows.len()]);
            next += 1;
            net.fill(black_box(&mut w), s.joints, &mut Arena::new(&mut buf))
                .expect("fill");
            black_box(&w);
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
