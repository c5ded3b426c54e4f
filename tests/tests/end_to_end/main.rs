//! The end-to-end tests that share one process: one binary links the builder once, and the
//! blobs `mograph_tests` builds (once per process) serve every module that uses them.
//! `zero_alloc` and `broken_mocap` stay binaries of their own: each installs a counting
//! global allocator.

mod bad_queries;
mod blob_hostile;
mod build_real;
mod completion;
mod foot_lock;
mod foot_slide;
mod fuzz_regressions;
mod place_end;
mod rotations;
mod transition_restore;
mod wide_codes;
