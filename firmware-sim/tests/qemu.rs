//! Host harness: builds the firmware-sized blob (`mograph build data/cmu data/cmu-expmap --clusters 40 --transition-net data/nets/cmu-120fps.mgtn`) and the
//! Cortex-M4F firmware (`scripts/firmware`), runs it under
//! `qemu-system-arm -machine mps2-an386 -cpu cortex-m4`, and checks what it printed against
//! the native runtime on the same blob, its RAM and flash against the budget, and that a
//! corrupted blob in flash gives an error code instead of a crash.
//!
//! Floats are compared bit for bit (tolerance 0): the runtime uses only IEEE `+ - * /`,
//! `sqrt` and libm's software functions, with no fused multiply-add, so x86-64 and
//! thumbv7em give the same bits; and the discrete results (frames, segments) hang on float
//! comparisons, so a tolerance on the floats alone would mean nothing.
//!
//! Env: `MOGRAPH_FW_BLOB` uses that blob instead of building one; `MOGRAPH_FW_ELF` uses that
//! firmware instead of building it (it must embed the same blob).

use clap::Parser;
use mograph_firmware_sim::config::{self, COMPLETE_K, HISTORY, PREDICT_K, SEARCH_HASHED, SEARCH_K};
use mograph_firmware_sim::protocol::{self, floats_hash, frames_hash, sampled_frames, Bits};
use mograph_firmware_sim::queries::{self, COMPLETIONS, PREDICTIONS, SEARCHES};
use mograph_firmware_sim::Clock;
use mograph_runtime::blob::{align_up, Header, SectionKind, MAX_JOINTS, PREFIX_LEN};
use mograph_runtime::restore::{RestoreJob, RestoreOptions};
use mograph_runtime::rotations::SourcePoseJob;
use mograph_runtime::search::{
    CompletionJob, PathPlan, PoseMatch, PoseSearchJob, PredictionJob, SearchMode,
};
use mograph_runtime::{Arena, Blob};
use object::{Object, ObjectSection};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

const RAM_BUDGET: usize = 256 * 1024;
const FLASH_BUDGET: u64 = 4 * 1024 * 1024;
const QEMU_TIMEOUT: Duration = Duration::from_secs(300);

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn work() -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("firmware-sim");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A path from the environment; relative ones are taken from this package's folder (where
/// `cargo test` starts the binary; some tests change directory later).
fn from_env(p: std::ffi::OsString) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// The blob: `mograph build data/cmu data/cmu-expmap --clusters 40 --transition-net data/nets/cmu-120fps.mgtn` (the CLI's own code path).
fn blob_path() -> &'static PathBuf {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| {
        if let Some(p) = std::env::var_os("MOGRAPH_FW_BLOB") {
            return from_env(p);
        }
        let out = work().join("graph.mgb");
        // From the repository root on `data/cmu` and `data/cmu-expmap`, as the command is given (sequence names
        // record the input path); every other path in this binary is absolute.
        std::env::set_current_dir(root()).unwrap();
        let cli = mograph::cli::Cli::parse_from([
            "mograph".into(),
            "build".into(),
            "data/cmu".into(),
            "data/cmu-expmap".into(),
            "--clusters".into(),
            "40".into(),
            "--transition-net".into(),
            "data/nets/cmu-120fps.mgtn".into(),
            "--out".into(),
            out.clone().into_os_string(),
        ]);
        mograph::cli::run(cli)
            .expect("mograph build data/cmu data/cmu-expmap --clusters 40 --transition-net data/nets/cmu-120fps.mgtn");
        out
    })
}

fn blob_bytes() -> &'static [u8] {
    static B: OnceLock<Vec<u8>> = OnceLock::new();
    B.get_or_init(|| std::fs::read(blob_path()).unwrap())
}

/// Runs `scripts/firmware BLOB OUT [GOLDEN]`; one build at a time (they share a target dir).
fn build_firmware(blob: &Path, out: &Path, golden: Option<&Path>) {
    build_firmware_with_arena(blob, out, golden, None)
}

fn build_firmware_with_arena(blob: &Path, out: &Path, golden: Option<&Path>, arena: Option<usize>) {
    static BUILD: Mutex<()> = Mutex::new(());
    let _one = BUILD.lock().unwrap_or_else(|e| e.into_inner());
    let mut cmd = Command::new(root().join("scripts/firmware"));
    cmd.arg(blob).arg(out).args(golden);
    match arena {
        Some(a) => cmd.env("MOGRAPH_FW_ARENA", a.to_string()),
        None => cmd.env_remove("MOGRAPH_FW_ARENA"),
    };
    let st = cmd.status().expect("run scripts/firmware");
    assert!(st.success(), "scripts/firmware failed: {st}");
}

/// The firmware ELF with the blob in flash.
fn elf_path() -> &'static PathBuf {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| {
        if let Some(p) = std::env::var_os("MOGRAPH_FW_ELF") {
            return from_env(p);
        }
        let out = work().join("mograph-firmware.elf");
        build_firmware(blob_path(), &out, None);
        out
    })
}

struct QemuRun {
    /// QEMU's exit status (semihosting EXIT_SUCCESS gives 0, EXIT_FAILURE 1).
    status: Option<i32>,
    stdout: String,
    stderr: String,
    wall: Duration,
}

impl QemuRun {
    /// Lines starting with `tag`, split on spaces.
    fn records(&self, tag: &str) -> Vec<Vec<&str>> {
        self.stdout
            .lines()
            .map(|l| l.split(' ').collect::<Vec<_>>())
            .filter(|f| f.first() == Some(&tag))
            .collect()
    }
    /// The one line starting with `tag` and `sub`, fields as numbers.
    fn numbers(&self, tag: &str, sub: Option<&str>) -> Vec<u64> {
        let r = self
            .records(tag)
            .into_iter()
            .find(|f| sub.is_none() || f.get(1).copied() == sub)
            .unwrap_or_else(|| panic!("no {tag} {sub:?} line in:\n{}", self.stdout));
        r.iter()
            .skip(if sub.is_some() { 2 } else { 1 })
            .map(|v| v.parse().unwrap())
            .collect()
    }
}

/// Runs `elf` under QEMU: mps2-an386 (Cortex-M4F), semihosting, `-icount shift=0` so the
/// virtual clock (and SysTick) advances by one nanosecond per instruction.
fn qemu(elf: &Path) -> QemuRun {
    let t = Instant::now();
    let mut child = Command::new("qemu-system-arm")
        .args(["-cpu", "cortex-m4", "-machine", "mps2-an386", "-nographic"])
        .args(["-semihosting-config", "enable=on,target=native"])
        .args(["-icount", "shift=0", "-kernel"])
        .arg(elf)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("qemu-system-arm (scripts/setup installs it)");
    let mut so = child.stdout.take().unwrap();
    let mut se = child.stderr.take().unwrap();
    let ro = std::thread::spawn(move || {
        let mut s = String::new();
        so.read_to_string(&mut s).map(|_| s).unwrap_or_default()
    });
    let re = std::thread::spawn(move || {
        let mut s = String::new();
        se.read_to_string(&mut s).map(|_| s).unwrap_or_default()
    });
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st.code();
        }
        if t.elapsed() > QEMU_TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    QemuRun {
        status,
        stdout: ro.join().unwrap(),
        stderr: re.join().unwrap(),
        wall: t.elapsed(),
    }
}

/// Runs `elf` under QEMU and checks that it exited 0 with `END ok`.
fn qemu_ok(elf: &Path) -> QemuRun {
    let r = qemu(elf);
    assert_eq!(
        r.status,
        Some(0),
        "firmware failed (None = timeout):\n{}\n{}",
        r.stdout,
        r.stderr
    );
    assert!(r.stdout.lines().any(|l| l == "END ok"), "{}", r.stdout);
    r
}

fn good_run() -> &'static QemuRun {
    static R: OnceLock<QemuRun> = OnceLock::new();
    R.get_or_init(|| qemu_ok(elf_path()))
}

/// The protocol lines the native runtime gives for the firmware's queries, computed with
/// the host's own query helpers (`mograph::query`) where there is one. Tick fields and
/// arena use (which depends on the buffer's address) are left out.
fn expected_lines(blob: &Blob) -> Vec<String> {
    let j = blob.joints();
    let has_net = blob
        .header()
        .sections
        .iter()
        .any(|s| s.kind == SectionKind::TRANSITION_NET);
    let mut out = vec![format!(
        "BLOB {} {} {} {} {} {} {} {} {}",
        blob.len(),
        blob.frames(),
        blob.nodes(),
        blob.edge_count(),
        j,
        blob.sequence_count(),
        Bits(blob.fps()),
        blob.index().is_some() as u8,
        has_net as u8
    )];
    let mut pose = [[0.0f32; 3]; MAX_JOINTS];
    for (q, sq) in SEARCHES.iter().enumerate() {
        let f = queries::frame(blob, sq.at).unwrap();
        queries::pose(blob, f, q as u32, &mut pose).unwrap();
        for (name, mode) in [("exact", SearchMode::Exact), ("hashed", SEARCH_HASHED)] {
            let mut found = [PoseMatch::default(); SEARCH_K];
            let mut arena = vec![0u8; PoseSearchJob::arena_bytes(mode)];
            let n = PoseSearchJob {
                blob,
                pose: &pose[..j],
                mode,
                out: &mut found,
            }
            .run(&mut Arena::new(&mut arena))
            .unwrap();
            for (rank, m) in found[..n].iter().enumerate() {
                out.push(format!(
                    "MATCH {q} {name} {rank} {} {}",
                    m.frame,
                    Bits(m.distance)
                ));
            }
            out.push(format!("JOB {name} {q} {}", arena.len()));
        }
    }
    let restored = |out: &mut Vec<String>, kind: &str, q: usize, ms: &[mograph::query::Motion]| {
        for (k, m) in ms.iter().enumerate() {
            let p = &m.plan;
            let segs: String = p
                .segments()
                .iter()
                .map(|s| format!(" {}-{}", s.first, s.last))
                .collect();
            out.push(format!(
                "PATH {kind} {q} {k} {} {} {}{segs}",
                Bits(p.cost),
                p.jumps(),
                p.frames()
            ));
        }
        for (k, m) in ms.iter().enumerate() {
            let frames = m.frames.len() / j;
            let planned = config::out_bytes(blob, frames)
                + RestoreJob::arena_bytes(blob, m.plan.frames() as usize, frames);
            out.push(format!("JOB restore {q} {planned}"));
            out.push(format!(
                "FRAMES {kind} {q} {k} {frames} 0x{:08x}",
                frames_hash(&m.frames)
            ));
            for f in sampled_frames(frames) {
                let vals: String = m.frames[f * j..(f + 1) * j]
                    .iter()
                    .flatten()
                    .map(|v| format!(" {}", Bits(*v)))
                    .collect();
                out.push(format!("POSE {kind} {q} {k} {f}{vals}"));
            }
            if let (Some(rot), Some(quats), Some(trans)) =
                (blob.rotations(), &m.rotations, &m.translations)
            {
                let (s, slots) = (rot.joints(), rot.translation_slots());
                let planned =
                    config::rotation_restore_bytes(blob, m.plan.frames() as usize, frames);
                out.push(format!("JOB rotations {q} {planned}"));
                out.push(format!(
                    "ROTATIONS {kind} {q} {k} {frames} 0x{:08x} 0x{:08x}",
                    floats_hash(quats.iter().flatten()),
                    floats_hash(trans.iter().flatten())
                ));
                for f in sampled_frames(frames) {
                    let vals: String = trans[f * slots]
                        .iter()
                        .chain(quats[f * s..(f + 1) * s].iter().flatten())
                        .map(|v| format!(" {}", Bits(*v)))
                        .collect();
                    out.push(format!("ROT {kind} {q} {k} {f}{vals}"));
                }
                // The sampled frames' rotations back into canonical poses.
                let set = blob.rest_offset_set(m.plan.segments()[0].first).unwrap();
                for f in sampled_frames(frames) {
                    let mut pose = vec![[0.0f32; 3]; j];
                    SourcePoseJob {
                        blob,
                        rotations: &quats[f * s..(f + 1) * s],
                        translations: &trans[f * slots..(f + 1) * slots],
                        offset_set: set,
                        out: &mut pose,
                    }
                    .run()
                    .unwrap();
                    let vals: String = pose
                        .iter()
                        .flatten()
                        .map(|v| format!(" {}", Bits(*v)))
                        .collect();
                    out.push(format!("SRC {kind} {q} {k} {f}{vals}"));
                }
            }
        }
    };
    let mut start = vec![[0.0f32; 3]; MAX_JOINTS];
    let mut end = vec![[0.0f32; 3]; MAX_JOINTS];
    let options = config::completion_options();
    // Until the transition network lands (branch `net`), restore blends the jumps.
    out.push(format!(
        "TRANSITIONS {}",
        if has_net { "network" } else { "blend" }
    ));
    for (q, cq) in COMPLETIONS.iter().enumerate() {
        let v = 10 + 2 * q as u32;
        queries::pose(blob, queries::frame(blob, cq.start).unwrap(), v, &mut start).unwrap();
        queries::pose(blob, queries::frame(blob, cq.end).unwrap(), v + 1, &mut end).unwrap();
        let ms = mograph::query::complete(
            blob,
            &start[..j],
            &end[..j],
            cq.frames,
            COMPLETE_K,
            options,
            RestoreOptions::default(),
        )
        .unwrap();
        out.push(format!(
            "JOB complete {q} {}",
            CompletionJob::arena_bytes(blob, &options)
        ));
        out.push(format!("COMPLETE {q} {} {}", ms.len(), cq.frames));
        restored(&mut out, "complete", q, &ms);
    }
    let options = config::prediction_options();
    for (q, pq) in PREDICTIONS.iter().enumerate() {
        let mut hist = vec![[0.0f32; 3]; HISTORY * j];
        queries::history(
            blob,
            queries::frame(blob, pq.last).unwrap(),
            20 + q as u32,
            &mut hist,
        )
        .unwrap();
        let ms = mograph::query::predict(
            blob,
            &hist,
            pq.horizon,
            PREDICT_K,
            options,
            RestoreOptions::default(),
        )
        .unwrap();
        out.push(format!(
            "JOB predict {q} {}",
            config::history_bytes(blob)
                + PredictionJob::arena_bytes(&options)
                + PredictionJob::cache_bytes(&options, PREDICT_K, j)
        ));
        out.push(format!("PREDICT {q} {} {}", ms.len(), pq.horizon));
        restored(&mut out, "predict", q, &ms);
    }
    out
}

/// A firmware line with its tick and arena-use fields cut, as `expected_lines` has them.
fn comparable(line: &str) -> Option<String> {
    let f: Vec<&str> = line.split(' ').collect();
    let keep = match f[0] {
        "MATCH" | "PATH" | "POSE" | "ROT" | "SRC" | "BLOB" | "TRANSITIONS" => f.len(),
        "ROTATIONS" => 7,            // kind q k frames hashes (ticks cut)
        "JOB" => 4,                  // name q planned (used hangs on the arena's address)
        "COMPLETE" | "PREDICT" => 4, // q found frames (ticks cut)
        "FRAMES" => 6,               // kind q k frames hash (ticks cut)
        _ => return None,
    };
    Some(f[..keep].join(" "))
}

/// Checks a firmware run's lines against the native runtime on the same blob; with
/// `every_query_finds`, also that every completion and prediction found a path (else that
/// some did).
fn check_against_native(run: &QemuRun, bytes: &[u8], every_query_finds: bool) {
    let blob = Blob::open(bytes).unwrap();
    let b = &run.records("BLOB")[0];
    assert_eq!(b[1], bytes.len().to_string());
    assert_eq!(b[2], blob.frames().to_string());
    let got: Vec<String> = run.stdout.lines().filter_map(comparable).collect();
    let want = expected_lines(&blob);
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        assert_eq!(g, w, "line {i} differs (firmware, then native)");
    }
    assert_eq!(got.len(), want.len(), "line counts differ");
    // Every query found something, and some completions jump between takes.
    let paths = run.records("PATH");
    for kind in ["COMPLETE", "PREDICT"] {
        let found: Vec<bool> = run
            .records(kind)
            .iter()
            .map(|r| r[2].parse::<usize>().unwrap() > 0)
            .collect();
        if every_query_finds {
            assert!(found.iter().all(|&f| f), "{kind} {found:?}");
        } else {
            assert!(found.iter().any(|&f| f), "{kind} {found:?}");
        }
    }
    assert!(paths
        .iter()
        .any(|r| r[1] == "complete" && r[5].parse::<u32>().unwrap() >= 1));
    // Arena use never exceeds what the job planned.
    for r in run.records("JOB") {
        let (planned, used): (usize, usize) = (r[3].parse().unwrap(), r[4].parse().unwrap());
        assert!(used <= planned, "{r:?}");
    }
}

#[test]
fn firmware_answers_equal_the_native_runtime_bit_for_bit() {
    let bytes = blob_bytes();
    let blob = Blob::open(bytes).unwrap();
    assert!(blob.frames() >= 20_000, "{} frames", blob.frames());
    assert!(
        blob.transition_net().is_some(),
        "the firmware blob carries the transition network"
    );
    check_against_native(good_run(), bytes, true);
}

/// The rotations firmware: CMU subject 131 (one hierarchy, so the blob stores rotations)
/// at its own 120 fps with the bundled network,
/// `mograph build data/cmu/131_01.bvh data/cmu/131_02.bvh data/cmu/131_03.bvh --clusters 20
/// --transition-net data/nets/cmu-120fps.mgtn`. The big firmware blob has no rotations: two
/// CMU hierarchies are mixed in `data`, and 22k frames of rotations would not fit in flash.
fn rotations_run() -> &'static (Vec<u8>, QemuRun) {
    static R: OnceLock<(Vec<u8>, QemuRun)> = OnceLock::new();
    R.get_or_init(|| {
        let out = work().join("rotations.mgb");
        std::env::set_current_dir(root()).unwrap();
        let mut args: Vec<std::ffi::OsString> = vec!["mograph".into(), "build".into()];
        for f in ["131_01", "131_02", "131_03"] {
            args.push(format!("data/cmu/{f}.bvh").into());
        }
        for a in [
            "--clusters",
            "20",
            "--transition-net",
            "data/nets/cmu-120fps.mgtn",
        ] {
            args.push(a.into());
        }
        args.push("--out".into());
        args.push(out.clone().into_os_string());
        mograph::cli::run(mograph::cli::Cli::parse_from(args)).expect("build the rotations blob");
        let elf = work().join("mograph-firmware-rotations.elf");
        build_firmware(&out, &elf, None);
        let r = qemu_ok(&elf);
        let ram = r.numbers("RAM", None);
        assert!(ram[0] as usize <= RAM_BUDGET, "RAM {ram:?}");
        let sizes = elf_sizes(&std::fs::read(&elf).unwrap());
        assert!(sizes.flash_end <= FLASH_BUDGET, "flash {}", sizes.flash_end);
        eprintln!(
            "rotations firmware: RAM {} of {RAM_BUDGET}, flash {} of {FLASH_BUDGET}",
            ram[0], sizes.flash_end
        );
        (std::fs::read(&out).unwrap(), r)
    })
}

#[test]
fn firmware_rotations_equal_the_native_runtime_bit_for_bit() {
    let (bytes, run) = rotations_run();
    let blob = Blob::open(bytes).unwrap();
    assert!(blob.rotations().is_some(), "the blob stores rotations");
    assert!(blob.transition_net().is_some());
    // The fixed queries are placed for the big blob; on three takes some find no path.
    check_against_native(run, bytes, false);
    let results = run.records("FRAMES").len();
    assert!(results > 0);
    assert_eq!(
        run.records("ROTATIONS").len(),
        results,
        "every result has rotations"
    );
    assert_eq!(run.records("ROT").len(), 3 * results);
    assert_eq!(run.records("SRC").len(), 3 * results);
}

/// A clock for the native run of the firmware's own code.
struct NoClock;
impl Clock for NoClock {
    fn ticks(&mut self) -> u64 {
        0
    }
}

#[test]
fn the_firmware_program_run_natively_prints_the_same_lines() {
    let bytes = blob_bytes();
    let blob = Blob::open(bytes).unwrap();
    let mut arena = vec![0u8; config::arena_needed(&blob)];
    let mut text = String::new();
    mograph_firmware_sim::run(bytes, &mut arena, &mut text, &mut NoClock).unwrap();
    let native: Vec<String> = text.lines().filter_map(comparable).collect();
    let fw: Vec<String> = good_run().stdout.lines().filter_map(comparable).collect();
    assert_eq!(native, fw);
}

struct Sizes {
    text: u64,
    rodata: u64,
    data: u64,
    bss: u64,
    flash_end: u64,
    ram_end: u64,
}

fn elf_sizes(elf: &[u8]) -> Sizes {
    let f = object::File::parse(elf).unwrap();
    let size = |n: &str| f.section_by_name(n).map(|s| s.size()).unwrap_or(0);
    let mut flash_end = 0;
    let mut ram_end = 0;
    for s in f.sections() {
        let name = s.name().unwrap_or("");
        if s.size() == 0 || s.address() == 0 && !name.starts_with(".vector") {
            continue; // debug info and empty sections
        }
        let end = s.address() + s.size();
        if s.address() >= 0x2000_0000 {
            ram_end = ram_end.max(end);
        } else {
            flash_end = flash_end.max(end);
        }
    }
    // .data is loaded from flash after .rodata.
    flash_end += size(".data");
    Sizes {
        text: size(".text") + size(".vector_table"),
        rodata: size(".rodata"),
        data: size(".data"),
        bss: size(".bss") + size(".uninit"),
        flash_end,
        ram_end,
    }
}

#[test]
fn firmware_fits_flash_and_ram_budget() {
    let run = good_run();
    let elf = std::fs::read(elf_path()).unwrap();
    let s = elf_sizes(&elf);
    let blob_len = blob_bytes().len() as u64;
    assert!(
        s.flash_end <= FLASH_BUDGET,
        "flash image {} bytes",
        s.flash_end
    );
    assert!(s.ram_end <= 0x2000_0000 + RAM_BUDGET as u64);

    let stack = run.numbers("STACK", None);
    let st = run.numbers("STATIC", None);
    let ram = run.numbers("RAM", None);
    let plan = run.numbers("ARENA", Some("plan"));
    let peak = run.numbers("ARENA", Some("peak"));
    let statics = (st[0] + st[1] + st[2]) as usize;
    assert_eq!(statics as u64, s.data + s.bss, "STATIC line vs ELF");
    assert_eq!(ram[0] as usize, statics + stack[0] as usize);
    assert_eq!(ram[1] as usize, RAM_BUDGET);
    assert!(
        ram[0] as usize <= RAM_BUDGET,
        "RAM {} > {RAM_BUDGET}",
        ram[0]
    );
    assert!(plan[0] <= plan[1] && peak[0] <= peak[1]);
    let blob = Blob::open(blob_bytes()).unwrap();
    assert_eq!(plan[0] as usize, config::arena_needed(&blob));

    // Timing: CLOCK gives SysTick ticks of a 2,000,000-instruction loop; with -icount
    // shift=0 that is instructions per tick.
    let clock = run.numbers("CLOCK", Some("systick"));
    let ipt = clock[0] as f64 / clock[1] as f64;
    let completes: Vec<f64> = run
        .records("COMPLETE")
        .iter()
        .map(|r| r[4].parse::<f64>().unwrap() * ipt)
        .collect();
    let predicts: Vec<f64> = run
        .records("PREDICT")
        .iter()
        .map(|r| r[4].parse::<f64>().unwrap() * ipt)
        .collect();
    let restores: Vec<f64> = run
        .records("FRAMES")
        .iter()
        .filter(|r| r[1] == "complete")
        .map(|r| r[6].parse::<f64>().unwrap() * ipt)
        .collect();
    let open = run.numbers("OPEN", None)[0] as f64 * ipt;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    eprintln!(
        "firmware report\n  flash: .text {} B (vector table included), .rodata {} B \
         (blob {blob_len} B + {} B other), .data {} B; image {} B of {FLASH_BUDGET}\n  \
         RAM: static {statics} B (arena {} B), stack high-water {} B, arena peak {} B \
         (planned {}), total {} B of {RAM_BUDGET}\n  QEMU -icount shift=0 ({ipt:.1} \
         instructions per SysTick tick): open+validate {:.2} M instr, completion search \
         {:.2} M instr per query (max {:.2}), restore {:.2} M instr per result, prediction \
         {:.2} M instr per query; whole run {:.2} s wall",
        s.text,
        s.rodata,
        s.rodata - blob_len,
        s.data,
        s.flash_end,
        plan[1],
        stack[0],
        peak[0],
        plan[0],
        ram[0],
        open / 1e6,
        mean(&completes) / 1e6,
        completes.iter().cloned().fold(0.0, f64::max) / 1e6,
        mean(&restores) / 1e6,
        mean(&predicts) / 1e6,
        run.wall.as_secs_f64()
    );
}

/// Offset of the blob inside the ELF file (the flash image holds it verbatim).
fn blob_offset(elf: &[u8], blob: &[u8]) -> usize {
    let head = &blob[..64];
    let at = elf
        .windows(head.len())
        .position(|w| w == head)
        .expect("blob in the ELF");
    assert_eq!(&elf[at..at + blob.len()], blob);
    at
}

fn split_header(bytes: &[u8]) -> (Header, usize) {
    let hl = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let h: Header = postcard::from_bytes(&bytes[PREFIX_LEN..PREFIX_LEN + hl]).unwrap();
    (h, align_up(PREFIX_LEN + hl).unwrap())
}

/// Re-encodes the header with both checksums fixed, so validation past them is tested.
fn fix_checksums(bytes: &mut [u8]) {
    let (mut h, start) = split_header(bytes);
    h.payload_crc = crc32fast::hash(&bytes[start..]);
    let enc = postcard::to_allocvec(&h).unwrap();
    assert!(align_up(PREFIX_LEN + enc.len()).unwrap() <= start);
    bytes[12..16].copy_from_slice(&(enc.len() as u32).to_le_bytes());
    bytes[16..20].copy_from_slice(&crc32fast::hash(&enc).to_le_bytes());
    bytes[PREFIX_LEN..PREFIX_LEN + enc.len()].copy_from_slice(&enc);
}

fn section(bytes: &[u8], kind: SectionKind) -> usize {
    let (h, _) = split_header(bytes);
    h.sections.iter().find(|s| s.kind == kind).unwrap().offset as usize
}

#[test]
fn corrupted_blob_in_flash_gives_an_error_code_not_a_crash() {
    let blob = blob_bytes();
    let elf = std::fs::read(elf_path()).unwrap();
    let at = blob_offset(&elf, blob);
    type Corrupt = fn(&mut [u8]);
    let cases: [(&str, u32, Corrupt); 6] = [
        ("magic", 11, |b| b[0] ^= 0xff),
        ("version", 12, |b| b[8] ^= 0x02),
        ("header byte", 14, |b| b[PREFIX_LEN + 5] ^= 0x10),
        ("payload byte", 14, |b| {
            let n = b.len();
            b[n / 2] ^= 0x01
        }),
        ("edge target past the last node, checksums fixed", 18, |b| {
            let o = section(b, SectionKind::EDGE_TARGETS);
            b[o..o + 4].copy_from_slice(&u32::MAX.to_le_bytes());
            fix_checksums(b);
        }),
        (
            "cluster member past the last frame, checksums fixed",
            18,
            |b| {
                let o = section(b, SectionKind::CLUSTER_MEMBERS);
                b[o + 8..o + 12].copy_from_slice(&0x7fff_ffffu32.to_le_bytes());
                fix_checksums(b);
            },
        ),
    ];
    for (name, code, corrupt) in cases {
        let mut bad = blob.to_vec();
        corrupt(&mut bad);
        // The native runtime's verdict, for the record.
        let native = Blob::open(&bad)
            .err()
            .expect("corrupted blob must not open");
        assert_eq!(protocol::blob_error_code(&native), code, "{name}: {native}");
        // The same code as the C ABI gives.
        let status = mograph_capi::MographStatus::from(mograph_runtime::Error::Blob(native));
        assert_eq!(status as u32, code, "{name}: C ABI status {status:?}");
        let mut img = elf.clone();
        img[at..at + bad.len()].copy_from_slice(&bad);
        let path = work().join(format!("corrupt-{}.elf", name.split(' ').next().unwrap()));
        std::fs::write(&path, &img).unwrap();
        let r = qemu(&path);
        assert_eq!(
            r.status,
            Some(1),
            "{name}: exit {:?}\n{}",
            r.status,
            r.stdout
        );
        let err = r.records("ERROR");
        assert_eq!(err.len(), 1, "{name}: {}", r.stdout);
        assert_eq!(err[0][1], code.to_string(), "{name}: {}", r.stdout);
        assert_eq!(err[0][2], "open");
        let want = format!("ERROR {code} open {native}");
        assert!(r.stdout.lines().any(|l| l == want), "{name}: {}", r.stdout);
        assert!(r.stdout.lines().any(|l| l == "END error"), "{name}");
        assert!(
            !r.stdout.contains("PANIC") && !r.stdout.contains("HARDFAULT"),
            "{name}: {}",
            r.stdout
        );
        // Stack and RAM are still reported after the error.
        assert!(r.numbers("RAM", None)[0] as usize <= RAM_BUDGET);
    }
}

#[test]
fn query_options_are_valid_on_the_host_too() {
    // The firmware's options pass the runtime's own validation (a cheap guard that keeps
    // an edit of config.rs from turning every firmware answer into an error line).
    let blob = Blob::open(blob_bytes()).unwrap();
    let j = blob.joints();
    let mut p = vec![[0.0f32; 3]; j];
    blob.pose(0, &mut p).unwrap();
    let mut plans = [PathPlan::default(); COMPLETE_K];
    let job = CompletionJob {
        blob: &blob,
        start: &p,
        end: &p,
        frames: config::MAX_COMPLETE_FRAMES,
        options: config::completion_options(),
        out: &mut plans,
    };
    job.validate().unwrap();
    let hist = vec![p[0]; j * HISTORY];
    let mut plans = [PathPlan::default(); PREDICT_K];
    PredictionJob {
        blob: &blob,
        history: &hist,
        horizon: config::MAX_HORIZON,
        options: config::prediction_options(),
        out: &mut plans,
    }
    .validate()
    .unwrap();
}

/// The golden file's blob: the checked-in one, or else the same deterministic build its
/// README gives (`mograph build data/cmu --fps 30`, run from the repository root, since
/// sequence names record the input path as given); its CRC must be the golden file's.
fn golden_blob(g: &mograph_golden::Golden) -> PathBuf {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| find_or_build_golden_blob(g)).clone()
}

fn find_or_build_golden_blob(g: &mograph_golden::Golden) -> PathBuf {
    let stored = mograph_golden::dir().join(&g.blob);
    let path = if stored.exists() {
        stored
    } else {
        let out = work().join(&g.blob);
        // Every other path in this test binary is absolute, so changing directory is safe.
        std::env::set_current_dir(root()).unwrap();
        let cli = mograph::cli::Cli::parse_from([
            "mograph",
            "build",
            "data/cmu",
            "--fps",
            "30",
            "--out",
            out.to_str().unwrap(),
        ]);
        mograph::cli::run(cli).expect("build the golden blob");
        out
    };
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(
        crc32fast::hash(&bytes),
        g.blob_crc32,
        "{} is not the golden file's blob",
        path.display()
    );
    path
}

fn bits(s: &str) -> f32 {
    f32::from_bits(u32::from_str_radix(s.trim_start_matches("0x"), 16).unwrap())
}

/// The golden answers as the firmware printed them.
fn parse_golden(
    run: &QemuRun,
    expected: &mograph_golden::Golden,
    blob: &Blob,
) -> mograph_golden::Golden {
    use mograph_golden::{Match, PathAnswer, Query, Restored, Rotated, RotationSample, Sample};
    let mut got = expected.clone();
    let of = |tag: &str, kind: Option<&str>, q: usize| -> Vec<Vec<String>> {
        run.records(tag)
            .into_iter()
            .filter(|r| match kind {
                Some(k) => r[1] == k && r[2] == q.to_string(),
                None => r[1] == q.to_string(),
            })
            .map(|r| r.iter().map(|s| s.to_string()).collect())
            .collect()
    };
    let paths = |kind: &str, q: usize| -> Vec<PathAnswer> {
        of("PATH", Some(kind), q)
            .iter()
            .map(|r| PathAnswer {
                cost: bits(&r[4]),
                jumps: r[5].parse().unwrap(),
                natural_frames: r[6].parse().unwrap(),
                segments: r[7..]
                    .iter()
                    .map(|s| {
                        let (a, b) = s.split_once('-').unwrap();
                        [a.parse().unwrap(), b.parse().unwrap()]
                    })
                    .collect(),
            })
            .collect()
    };
    let restored = |kind: &str, q: usize| -> Option<Restored> {
        let fr = of("FRAMES", Some(kind), q);
        let fr = fr.first()?;
        let frames: u32 = fr[4].parse().unwrap();
        let job = of("JOB", Some("restore"), q);
        let planned: usize = job[0][3].parse().unwrap();
        Some(Restored {
            frames,
            arena_bytes: planned - config::out_bytes(blob, frames as usize),
            samples: of("POSE", Some(kind), q)
                .iter()
                .map(|r| Sample {
                    frame: r[4].parse().unwrap(),
                    pose: r[5..]
                        .chunks(3)
                        .map(|c| [bits(&c[0]), bits(&c[1]), bits(&c[2])])
                        .collect(),
                })
                .collect(),
        })
    };
    // `ROT` lines hold the root's translation and every joint's rotation.
    let rotated = |kind: &str, q: usize| -> Option<Rotated> {
        let rot = blob.rotations()?;
        let (joints, slots) = (rot.joints(), rot.translation_slots());
        assert_eq!(slots, 1, "ROT lines print the root's translation only");
        let fr = of("ROTATIONS", Some(kind), q);
        let frames: u32 = fr.first()?[4].parse().unwrap();
        let job = of("JOB", Some("rotations"), q);
        let planned: usize = job[0][3].parse().unwrap();
        let outputs = config::rotation_restore_bytes(blob, 0, frames as usize)
            - mograph_runtime::rotations::RotationRestoreJob::arena_bytes(blob, 0, frames as usize);
        Some(Rotated {
            frames,
            arena_bytes: planned - outputs,
            joints,
            slots,
            samples: of("ROT", Some(kind), q)
                .iter()
                .map(|r| {
                    let v: Vec<f32> = r[5..].iter().map(|s| bits(s)).collect();
                    assert_eq!(v.len(), 3 + 4 * joints, "{r:?}");
                    RotationSample {
                        frame: r[4].parse().unwrap(),
                        translations: vec![[v[0], v[1], v[2]]],
                        rotations: v[3..].chunks(4).map(|c| [c[0], c[1], c[2], c[3]]).collect(),
                    }
                })
                .collect(),
        })
    };
    for (q, query) in got.queries.iter_mut().enumerate() {
        match query {
            Query::PoseSearch { answer, .. } => {
                answer.matches = of("MATCH", None, q)
                    .iter()
                    .map(|r| Match {
                        frame: r[4].parse().unwrap(),
                        distance: bits(&r[5]),
                    })
                    .collect();
                assert_eq!(answer.matches.len(), expected_len(expected, q));
            }
            Query::Completion { answer, .. } => {
                answer.paths = paths("complete", q);
                answer.restored = restored("complete", q);
                answer.rotated = rotated("complete", q);
            }
            Query::Prediction { answer, .. } => {
                answer.paths = paths("predict", q);
                answer.restored = restored("predict", q);
                answer.rotated = rotated("predict", q);
            }
        }
    }
    got
}

fn expected_len(g: &mograph_golden::Golden, q: usize) -> usize {
    match &g.queries[q] {
        mograph_golden::Query::PoseSearch { answer, .. } => answer.matches.len(),
        _ => 0,
    }
}

#[test]
fn golden_queries_on_the_firmware_match_the_golden_file() {
    let g = mograph_golden::load();
    let blob_file = golden_blob(&g);
    let bytes = std::fs::read(&blob_file).unwrap();
    let blob = Blob::open(&bytes).unwrap();
    let elf = work().join("mograph-firmware-golden.elf");
    build_firmware(&blob_file, &elf, Some(&mograph_golden::golden_path()));
    let run = qemu(&elf);
    assert_eq!(run.status, Some(0), "{}\n{}", run.stdout, run.stderr);
    assert_eq!(run.numbers("GOLDEN", None)[0] as usize, g.queries.len());
    assert!(run.numbers("RAM", None)[0] as usize <= RAM_BUDGET);
    // Arena sizes the firmware planned are the golden file's.
    // (Restores and rotation restores are not golden queries of their own: their arena
    // sizes are in the answers, which `parse_golden` reads back from these lines.)
    for r in run.records("JOB") {
        if r[1] == "restore" || r[1] == "rotations" {
            continue;
        }
        let q: usize = r[2].parse().unwrap();
        // A prediction may also use its optional cache (same answers, checked below).
        let want = match &g.queries[q] {
            mograph_golden::Query::PoseSearch { arena_bytes, .. }
            | mograph_golden::Query::Completion { arena_bytes, .. } => *arena_bytes,
            mograph_golden::Query::Prediction {
                arena_bytes,
                options,
                k,
                ..
            } => *arena_bytes + PredictionJob::cache_bytes(&(*options).into(), *k, blob.joints()),
        };
        assert_eq!(r[3].parse::<usize>().unwrap(), want, "{r:?}");
    }
    let got = parse_golden(&run, &g, &blob);
    let d = mograph_golden::diff(&g, &got);
    assert!(d.is_empty(), "firmware vs golden.json:\n{}", d.join("\n"));
    // Stronger than the file's tolerances: every float is the same value.
    assert_eq!(
        got, g,
        "firmware answers are within tolerance but not bit-identical"
    );
}

#[test]
fn firmware_with_too_small_an_arena_says_so_and_fails() {
    // The golden blob builds fast and needs about 79 KB; give it 16 KiB.
    let g = mograph_golden::load();
    let blob_file = golden_blob(&g);
    let elf = work().join("mograph-firmware-small-arena.elf");
    build_firmware_with_arena(&blob_file, &elf, None, Some(16 * 1024));
    let r = qemu(&elf);
    assert_eq!(r.status, Some(1), "{}", r.stdout);
    let plan = r.numbers("ARENA", Some("plan"));
    assert_eq!(plan[1], 16 * 1024);
    assert!(plan[0] > plan[1]);
    let err = r.records("ERROR");
    assert_eq!(err.len(), 1, "{}", r.stdout);
    assert_eq!(err[0][1], protocol::ERR_ARENA_BUDGET.to_string());
    assert!(r.stdout.lines().any(|l| l == "END error"));
    assert!(!r.stdout.contains("PANIC") && !r.stdout.contains("HARDFAULT"));
}

/// The firmware's side of `capi/tests/wasm.rs`'s check: every panic site the optimizer
/// keeps stores its `Location`, file name included, in `.rodata`, so the runtime's file
/// names there are panic paths in its code (listed with the line and column that follow
/// each name's address in the section: `scripts/panic-sites ELF`). Only `.rodata` is read,
/// since the debug info names every file. The firmware's own code (`firmware-sim/src`)
/// counts too: it is what a device integration would start from.
#[test]
fn firmware_rodata_holds_no_panic_location_in_its_code() {
    let elf = std::fs::read(elf_path()).unwrap();
    let f = object::File::parse(&*elf).unwrap();
    let ro = f.section_by_name(".rodata").expect(".rodata");
    let bytes = ro.data().unwrap();
    let pats: [&[u8]; 2] = [b"runtime/src/", b"firmware-sim/src/"];
    let found: Vec<String> = (0..bytes.len())
        .filter(|&i| pats.iter().any(|p| bytes[i..].starts_with(p)))
        .map(|i| {
            let name: Vec<u8> = bytes[i..]
                .iter()
                .take_while(|b| b.is_ascii_alphanumeric() || b"/_.".contains(b))
                .copied()
                .collect();
            String::from_utf8_lossy(&name).into_owned()
        })
        .collect();
    assert!(
        found.is_empty(),
        "panic locations in the firmware's .rodata: {found:?}"
    );
}
