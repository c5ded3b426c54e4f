//! Writing the `.mgb` blob the runtime reads (layout in `mograph_runtime::blob`).

mod write;

pub use write::{
    leg_chains, quantize_poses, tiny_example, BlobContents, BlobWriter, IndexContents,
    SourceRotations,
};
