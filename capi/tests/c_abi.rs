//! Builds the static library, compiles `tests/c/test.c` with the machine's gcc against it
//! and runs it on the golden queries: it must print PASS.
//!
//! The golden file is flattened to whitespace-separated tokens for the C program (floats
//! in shortest round-trip form), so the C side needs no JSON parser.

mod common;

use common::{build_library, flatten, root, run};
use std::process::Command;

#[test]
fn c_program_matches_the_golden_answers() {
    let root = root();
    let td = build_library();
    let lib = td.join("debug/libmograph_capi.a");
    assert!(lib.exists(), "{} was not built", lib.display());
    let exe = td.join("mograph_c_test");
    run(Command::new("gcc")
        .args([
            "-std=c99",
            "-O1",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
        ])
        .arg("-I")
        .arg(root.join("capi/include"))
        .arg(root.join("capi/tests/c/test.c"))
        .arg(&lib)
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&exe));

    let g = mograph_golden::load();
    let queries = td.join("golden-queries.txt");
    std::fs::write(&queries, flatten(&g)).unwrap();
    let out = run(Command::new(&exe)
        .arg(mograph_golden::dir().join(&g.blob))
        .arg(&queries));
    println!("{out}");
    assert!(out.lines().any(|l| l == "PASS"), "no PASS:\n{out}");
}
