//! Synthetic test data: a 17-joint stick figure (Human3.6M-like order) walking, turning or
//! standing. Gaits share their cycle, so different sequences revisit the same poses and
//! transitions between them make sense.

use super::distance::{normalisers, NodeMetric};
use super::nodes::{place_nodes, Nodes};
use super::{Database, SeqRange};

/// Joints per frame.
pub const JOINTS: usize = 17;

/// How one sequence moves.
#[derive(Clone, Copy, Debug)]
pub struct Gait {
    /// Forward speed, m/frame.
    speed: f32,
    /// Heading change, rad/frame.
    turn: f32,
    /// Leg swing amplitude, rad.
    swing: f32,
    /// Gait phase advance, rad/frame.
    rate: f32,
    /// Initial phase and heading, rad.
    phase: f32,
    heading: f32,
    /// Hip lowering, m.
    crouch: f32,
}

impl Gait {
    fn base(i: usize) -> Gait {
        let x = i as f32;
        Gait {
            speed: 0.04,
            turn: 0.0,
            swing: 0.45,
            rate: std::f32::consts::TAU / 32.0,
            phase: 0.7 * x,
            heading: 1.3 * x,
            crouch: 0.0,
        }
    }
    /// Walking straight (variant `i` shifts phase, heading and pace a little).
    pub fn walk(i: usize) -> Gait {
        let g = Gait::base(i);
        Gait {
            speed: 0.035 + 0.004 * (i % 4) as f32,
            rate: g.rate * (1.0 + 0.05 * (i % 3) as f32),
            ..g
        }
    }
    /// Walking in circles.
    pub fn turn(i: usize) -> Gait {
        Gait {
            turn: if i.is_multiple_of(2) { 0.02 } else { -0.03 },
            ..Gait::walk(i)
        }
    }
    /// Standing, swaying a little and sometimes crouching.
    pub fn stand(i: usize) -> Gait {
        Gait {
            speed: 0.0,
            swing: 0.05,
            rate: std::f32::consts::TAU / 90.0,
            crouch: 0.1 * (i % 3) as f32,
            ..Gait::base(i)
        }
    }
}

/// The pose at phase `phi`, body frame (x right, z forward), root over the origin.
fn body(g: &Gait, phi: f32) -> [[f32; 3]; JOINTS] {
    let (s, c) = phi.sin_cos();
    let hip_y = 0.92 - g.crouch + 0.02 * (2.0 * phi).cos();
    let leg = |side: f32, sw: f32| {
        let hip = [0.12 * side, hip_y, 0.0];
        let knee_bend = 0.4 * (-sw).max(0.0) + 1.5 * g.crouch;
        let knee = [hip[0], hip[1] - 0.45 * sw.cos(), hip[2] + 0.45 * sw.sin()];
        let shin = sw - knee_bend;
        let foot = [
            knee[0],
            knee[1] - 0.45 * shin.cos(),
            knee[2] + 0.45 * shin.sin(),
        ];
        [hip, knee, foot]
    };
    let arm = |side: f32, sw: f32| {
        let sh = [0.18 * side, hip_y + 0.53, 0.0];
        let el = [
            sh[0] + 0.03 * side,
            sh[1] - 0.28 * sw.cos(),
            sh[2] + 0.28 * sw.sin(),
        ];
        let wr = [
            el[0],
            el[1] - 0.25 * (sw + 0.3).cos(),
            el[2] + 0.25 * (sw + 0.3).sin(),
        ];
        [sh, el, wr]
    };
    let r = leg(-1.0, g.swing * s);
    let l = leg(1.0, -g.swing * s);
    let la = arm(1.0, 0.8 * g.swing * s);
    let ra = arm(-1.0, -0.8 * g.swing * s);
    let lean = 0.03 * c * g.swing;
    [
        [0.0, hip_y, 0.0],
        r[0],
        r[1],
        r[2],
        l[0],
        l[1],
        l[2],
        [0.0, hip_y + 0.2, lean],
        [0.0, hip_y + 0.45, 2.0 * lean],
        [0.0, hip_y + 0.58, 2.0 * lean],
        [0.0, hip_y + 0.72, 2.0 * lean + 0.05],
        la[0],
        la[1],
        la[2],
        ra[0],
        ra[1],
        ra[2],
    ]
}

/// Concatenate sequences of the given lengths and gaits into one position buffer.
pub fn database(specs: &[(usize, Gait)]) -> (Vec<[f32; 3]>, Vec<SeqRange>) {
    let mut pos = Vec::new();
    let mut seqs = Vec::new();
    let mut start = 0;
    for (len, g) in specs {
        let (mut x, mut z, mut h) = (0.0f32, 0.0f32, g.heading);
        for f in 0..*len {
            let phi = g.phase + g.rate * f as f32;
            let (sh, ch) = h.sin_cos();
            for p in body(g, phi) {
                // rotate the body frame by the heading about +Y, then move to the root
                pos.push([ch * p[0] + sh * p[2] + x, p[1], -sh * p[0] + ch * p[2] + z]);
            }
            x += g.speed * sh;
            z += g.speed * ch;
            h += g.turn;
        }
        seqs.push(SeqRange { start, len: *len });
        start += len;
    }
    (pos, seqs)
}

/// What the graph stages' tests share: a synthetic database, nodes every 20 frames with a
/// 10-frame motion window, and the node metric (alpha 0.7) normalised over jumps of at
/// least 40 frames.
pub struct Fixture {
    /// Frame-major positions of every sequence.
    pub positions: Vec<[f32; 3]>,
    /// The placed nodes.
    pub nodes: Nodes,
    /// The normalised node metric.
    pub metric: NodeMetric,
    /// The pose and motion normalisers the metric carries.
    pub norms: (f32, f32),
}

impl Fixture {
    /// Builds the fixture for these sequences.
    pub fn new(specs: &[(usize, Gait)]) -> Fixture {
        let (positions, sequences) = database(specs);
        let db = at_30fps(&positions, &sequences);
        let nodes = place_nodes(&db, 20, 10);
        let metric = NodeMetric::new(&db, &nodes, 10, 0.7);
        let norms = normalisers(&metric, &nodes, 40);
        let metric = metric.with_norms(norms.0, norms.1);
        Fixture {
            positions,
            nodes,
            metric,
            norms,
        }
    }
}

/// A database view of synthetic frames at 30 fps.
pub fn at_30fps<'a>(positions: &'a [[f32; 3]], sequences: &'a [SeqRange]) -> Database<'a> {
    Database {
        joints: JOINTS,
        fps: 30.0,
        positions,
        sequences,
    }
}
