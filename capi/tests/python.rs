//! Builds the shared library and runs the Python binding (`capi/python/mograph.py`) on the
//! golden queries with `tests/python/golden_test.py`: it must print PASS. Needs `python3`
//! (3.8 or later, standard library only); `scripts/setup` installs it when missing.

mod common;

use common::{build_library, flatten, root, run};
use std::process::Command;

#[test]
fn python_binding_matches_the_golden_answers() {
    let root = root();
    assert!(
        Command::new("python3").arg("--version").output().is_ok(),
        "`python3` is not installed: scripts/setup installs it (apt-get install python3)"
    );
    let td = build_library();
    let lib = td.join("debug/libmograph_capi.so");
    assert!(lib.exists(), "{} is missing", lib.display());
    let g = mograph_golden::load();
    let queries = td.join("golden-queries-py.txt");
    std::fs::write(&queries, flatten(&g)).unwrap();
    let out = run(Command::new("python3")
        .arg(root.join("capi/tests/python/golden_test.py"))
        .arg(mograph_golden::dir().join(&g.blob))
        .arg(&queries)
        .env("MOGRAPH_LIB", &lib)
        .env("PYTHONDONTWRITEBYTECODE", "1"));
    println!("{out}");
    assert!(out.lines().any(|l| l == "PASS"), "no PASS:\n{out}");
}
