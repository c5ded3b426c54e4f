//! `mograph bench` on the bundled CMU takes: its tables come out whole, and its answers
//! fingerprint (what a speed-only change is checked against) is the same on every run.

use std::path::Path;
use std::process::Command;

fn data(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data/cmu")
        .join(name)
        .display()
        .to_string()
}

fn mograph(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_mograph"))
        .args(args)
        .output()
        .expect("run mograph");
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "mograph {args:?}: {}\n{text}",
        String::from_utf8_lossy(&out.stderr)
    );
    text
}

#[test]
fn bench_on_a_prebuilt_graph_repeats_its_answers() {
    let dir = tempfile::tempdir().unwrap();
    let graph = dir.path().join("g.mgb").display().to_string();
    let takes = ["02_01.bvh", "05_06.bvh", "131_01.bvh", "131_02.bvh"].map(data);
    let mut build = vec!["build"];
    build.extend(takes.iter().map(String::as_str));
    build.extend(["--fps", "30", "--clusters", "8", "--out", &graph]);
    mograph(&build);
    // One held-out take as the only input: every pose and pair comes from it.
    let held_out = data("131_03.bvh");
    let bench = || {
        mograph(&[
            "bench",
            &held_out,
            "--graph",
            &graph,
            "--queries",
            "5",
            "--completions",
            "6",
            "--seconds",
            "2",
            "--predictions",
            "2",
            "--sweep",
            "3:512",
        ])
    };
    let first = bench();
    // The completion table: a header, its rule and one row, each with 14 cells.
    let cells = |l: &str| l.trim_matches('|').split('|').count();
    let table: Vec<&str> = first
        .lines()
        .skip_while(|l| !l.starts_with("| graph |"))
        .take(3)
        .collect();
    assert_eq!(table.len(), 3, "{first}");
    for l in &table {
        assert_eq!(cells(l), 14, "{l}");
    }
    let row: Vec<&str> = table[2]
        .trim_matches('|')
        .split('|')
        .map(str::trim)
        .collect();
    assert_eq!(row[0], "100%", "{first}");
    assert!(row[10].ends_with("/6"), "found: {}", row[10]);
    // Restore times are there (the bundled takes have rotations, so both columns).
    assert!(
        row[12].parse::<f64>().is_ok() && row[13].parse::<f64>().is_ok(),
        "{first}"
    );
    // The completions' fingerprint, then each prediction row's (its last cell).
    let fingerprints = |text: &str| -> Vec<String> {
        let mut v: Vec<String> = text
            .lines()
            .filter(|l| l.starts_with("Completion answers"))
            .map(|l| l.rsplit(' ').next().unwrap_or("").to_string())
            .collect();
        for j in ["0", "2", "4", "6"] {
            for l in text.lines().filter(|l| l.starts_with(&format!("| {j} | "))) {
                let cells: Vec<&str> = l.trim_matches('|').split('|').map(str::trim).collect();
                v.push(cells.last().copied().unwrap_or("").to_string());
            }
        }
        v
    };
    let fp = fingerprints(&first);
    assert_eq!(fp.len(), 5, "{first}");
    assert!(
        fp.iter()
            .all(|f| f.len() == 16 && u64::from_str_radix(f, 16).is_ok()),
        "{fp:?}"
    );
    assert_eq!(
        fingerprints(&bench()),
        fp,
        "the same queries gave other answers"
    );
}
