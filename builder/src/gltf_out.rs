//! Writing binary glTF 2.0 (`.glb`): a result's source-skeleton rotations as an animated
//! node hierarchy, for engines and tools that import glTF. Checked by the Khronos
//! validator and by forward kinematics against the source take (no engine is tried).
//!
//! One node per source joint, named as in the source and nested as its hierarchy, at its
//! rest offset (metres; glTF and the project are both Y up and right-handed); a skin lists
//! every joint with the inverse of its rest transform, so importers make a skeleton of it
//! (there is no mesh: retarget by joint name). One animation, LINEAR samplers at the
//! graph's frame times: each joint's rotation, the root's translation, and the
//! translation of every joint the source animates. The `gltf` crate does the JSON and the
//! GLB container; this module only lays out the buffer.

use crate::bvh_out::BvhSkeleton;
use gltf::json;
use json::validation::Checked::Valid;
use json::validation::USize64;
use std::borrow::Cow;

/// The buffer under construction: f32 data, one view per accessor.
struct Builder {
    root: json::Root,
    bin: Vec<u8>,
    buffer: json::Index<json::Buffer>,
}

impl Builder {
    fn new() -> Builder {
        let mut root = json::Root::default();
        let buffer = root.push(json::Buffer {
            byte_length: USize64(0),
            extensions: Default::default(),
            extras: Default::default(),
            name: None,
            uri: None,
        });
        Builder {
            root,
            bin: Vec::new(),
            buffer,
        }
    }

    /// Appends `values` (`count` elements of `kind`) and returns their accessor.
    fn accessor(
        &mut self,
        values: &[f32],
        kind: json::accessor::Type,
        bounds: Option<(f32, f32)>,
    ) -> json::Index<json::Accessor> {
        let offset = self.bin.len();
        for v in values {
            self.bin.extend_from_slice(&v.to_le_bytes());
        }
        let view = self.root.push(json::buffer::View {
            buffer: self.buffer,
            byte_length: USize64::from(values.len() * 4),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            extensions: Default::default(),
            extras: Default::default(),
            name: None,
            target: None,
        });
        let per = kind.multiplicity();
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(values.len() / per.max(1)),
            component_type: Valid(json::accessor::GenericComponentType(
                json::accessor::ComponentType::F32,
            )),
            extensions: Default::default(),
            extras: Default::default(),
            type_: Valid(kind),
            min: bounds.map(|b| json::Value::from(vec![b.0])),
            max: bounds.map(|b| json::Value::from(vec![b.1])),
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    fn glb(mut self) -> anyhow::Result<Vec<u8>> {
        self.root.buffers[0].byte_length = USize64::from(self.bin.len());
        let json = json::serialize::to_vec(&self.root)?;
        let glb = gltf::binary::Glb {
            header: gltf::binary::Header {
                magic: *b"glTF",
                version: 2,
                // `to_vec` pads both chunks and writes the real length.
                length: 0,
            },
            json: Cow::Owned(json),
            bin: Some(Cow::Owned(self.bin)),
        };
        Ok(glb.to_vec()?)
    }
}

/// The GLB bytes of one motion: `rotations` is `frames * joints` local rotations
/// `[w, x, y, z]`, `translations` per frame the root translation then each animated
/// joint's local one (metres), as [`crate::bvh_out::write_bvh`] takes them.
pub fn write_glb(
    sk: &BvhSkeleton,
    fps: f32,
    name: &str,
    rotations: &[[f32; 4]],
    translations: &[[f32; 3]],
) -> anyhow::Result<Vec<u8>> {
    let n = sk.names.len();
    let slots = 1 + sk.animated.len();
    let frames = (translations.len() / slots).min(rotations.len() / n.max(1));
    anyhow::ensure!(
        n > 0 && frames > 0,
        "nothing to write: no joints or no frames"
    );
    let mut b = Builder::new();

    // Nodes at rest offsets, posed as on the first frame (what a viewer shows unanimated).
    let local_t = |f: usize, j: usize| -> [f32; 3] {
        if j == 0 {
            translations[f * slots]
        } else {
            match sk.animated.iter().position(|a| *a == j) {
                Some(k) => translations[f * slots + 1 + k],
                None => sk.offsets[j],
            }
        }
    };
    let xyzw = |q: [f32; 4]| {
        let l = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
        let l = if l > 0.0 { l } else { 1.0 };
        [q[1] / l, q[2] / l, q[3] / l, q[0] / l]
    };
    for (j, first) in rotations.iter().take(n).enumerate() {
        let children: Vec<_> = (0..n)
            .filter(|&c| sk.parents[c] == Some(j))
            .map(|c| json::Index::new(c as u32))
            .collect();
        b.root.push(json::Node {
            name: Some(sk.names[j].clone()),
            translation: Some(local_t(0, j)),
            rotation: Some(json::scene::UnitQuaternion(xyzw(*first))),
            children: (!children.is_empty()).then_some(children),
            ..Default::default()
        });
    }

    // The skin: every joint, with the inverse of its rest transform (offsets, no turn).
    let mut rest = vec![[0.0f32; 3]; n];
    for j in 0..n {
        let o = if j == 0 { [0.0; 3] } else { sk.offsets[j] };
        let p = sk.parents[j].map_or([0.0; 3], |p| rest[p]);
        rest[j] = [p[0] + o[0], p[1] + o[1], p[2] + o[2]];
    }
    let mut ibm = Vec::with_capacity(16 * n);
    for p in &rest {
        // Column-major translation by -p.
        ibm.extend_from_slice(&[
            1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -p[0], -p[1], -p[2], 1.0,
        ]);
    }
    let ibm = b.accessor(&ibm, json::accessor::Type::Mat4, None);
    b.root.push(json::Skin {
        extensions: Default::default(),
        extras: Default::default(),
        inverse_bind_matrices: Some(ibm),
        joints: (0..n).map(|j| json::Index::new(j as u32)).collect(),
        name: Some(sk.names[0].clone()),
        skeleton: Some(json::Index::new(0)),
    });
    let root_node = json::Index::new(0);
    b.root.push(json::Scene {
        extensions: Default::default(),
        extras: Default::default(),
        name: Some(name.to_string()),
        nodes: vec![root_node],
    });
    b.root.scene = Some(json::Index::new(0));

    // The animation.
    let times: Vec<f32> = (0..frames).map(|f| f as f32 / fps).collect();
    let last = times.last().copied().unwrap_or(0.0);
    let input = b.accessor(&times, json::accessor::Type::Scalar, Some((0.0, last)));
    let mut channels = Vec::new();
    let mut samplers = Vec::new();
    let mut channel = |b: &mut Builder, node: usize, values: Vec<f32>, rotation: bool| {
        let (kind, path) = if rotation {
            (
                json::accessor::Type::Vec4,
                json::animation::Property::Rotation,
            )
        } else {
            (
                json::accessor::Type::Vec3,
                json::animation::Property::Translation,
            )
        };
        let output = b.accessor(&values, kind, None);
        let sampler = json::Index::new(samplers.len() as u32);
        samplers.push(json::animation::Sampler {
            extensions: Default::default(),
            extras: Default::default(),
            input,
            interpolation: Valid(json::animation::Interpolation::Linear),
            output,
        });
        channels.push(json::animation::Channel {
            sampler,
            target: json::animation::Target {
                extensions: Default::default(),
                extras: Default::default(),
                node: json::Index::new(node as u32),
                path: Valid(path),
            },
            extensions: Default::default(),
            extras: Default::default(),
        });
    };
    for j in 0..n {
        let q: Vec<f32> = (0..frames)
            .flat_map(|f| xyzw(rotations[f * n + j]))
            .collect();
        channel(&mut b, j, q, true);
        if j == 0 || sk.animated.contains(&j) {
            let t: Vec<f32> = (0..frames).flat_map(|f| local_t(f, j)).collect();
            channel(&mut b, j, t, false);
        }
    }
    b.root.push(json::Animation {
        extensions: Default::default(),
        extras: Default::default(),
        channels,
        name: Some(name.to_string()),
        samplers,
    });
    b.glb()
}
