//! Unit quaternions `[w, x, y, z]` (Hamilton, column vectors: `v' = q v q*`).

/// A unit quaternion `[w, x, y, z]`.
pub type Quat = [f32; 4];

/// The identity rotation.
pub const IDENTITY: Quat = [1.0, 0.0, 0.0, 0.0];

/// Hamilton product `a · b` (apply `b`, then `a`).
#[inline]
pub fn mul(a: Quat, b: Quat) -> Quat {
    let [aw, ax, ay, az] = a;
    let [bw, bx, by, bz] = b;
    [
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ]
}

/// The inverse of a unit quaternion.
#[inline]
pub fn conj(q: Quat) -> Quat {
    [q[0], -q[1], -q[2], -q[3]]
}

/// `q / |q|`, or the identity for a (near) zero or non-finite `q`.
pub fn normalize(q: Quat) -> Quat {
    let n = libm::sqrtf(dot(q, q));
    if n > 1e-12 && n.is_finite() {
        [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
    } else {
        IDENTITY
    }
}

/// Four-dimensional dot product.
#[inline]
pub fn dot(a: Quat, b: Quat) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

/// Spherical interpolation from `a` (t = 0) to `b` (t = 1) along the shorter arc.
pub fn slerp(a: Quat, b: Quat, t: f32) -> Quat {
    let mut d = dot(a, b);
    let b = if d < 0.0 {
        d = -d;
        [-b[0], -b[1], -b[2], -b[3]]
    } else {
        b
    };
    if d > 0.9995 {
        // Nearly parallel: normalized lerp is exact to f32 precision here.
        return normalize([
            a[0] + (b[0] - a[0]) * t,
            a[1] + (b[1] - a[1]) * t,
            a[2] + (b[2] - a[2]) * t,
            a[3] + (b[3] - a[3]) * t,
        ]);
    }
    let theta = libm::acosf(d.min(1.0));
    let s = libm::sinf(theta);
    let wa = libm::sinf((1.0 - t) * theta) / s;
    let wb = libm::sinf(t * theta) / s;
    normalize([
        a[0] * wa + b[0] * wb,
        a[1] * wa + b[1] * wb,
        a[2] * wa + b[2] * wb,
        a[3] * wa + b[3] * wb,
    ])
}

/// `q` raised to `t` (the same axis, `t` times the angle), along the shorter arc.
pub fn scale(q: Quat, t: f32) -> Quat {
    slerp(IDENTITY, q, t)
}

/// The rotation taking `from` to `to`: `to · from*`.
pub fn delta(to: Quat, from: Quat) -> Quat {
    normalize(mul(to, conj(from)))
}

/// Rotates `v` by `q`.
pub fn rotate(q: Quat, v: [f32; 3]) -> [f32; 3] {
    let p = mul(mul(q, [0.0, v[0], v[1], v[2]]), conj(q));
    [p[1], p[2], p[3]]
}

/// Rotation by `theta` radians about +Y (the convention of [`crate::pose::Yaw`]).
pub fn yaw(theta: f32) -> Quat {
    [libm::cosf(theta * 0.5), 0.0, libm::sinf(theta * 0.5), 0.0]
}

/// Heading of `q`: the angle about +Y of the rotated +Z axis (atan2(x, z)).
pub fn heading(q: Quat) -> f32 {
    let f = rotate(q, [0.0, 0.0, 1.0]);
    libm::atan2f(f[0], f[2])
}

/// Rotation angle of `q` in radians, in [0, pi].
pub fn angle(q: Quat) -> f32 {
    let v = libm::sqrtf(q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    2.0 * libm::atan2f(v, q[0].abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_matches_the_floor_yaw() {
        let t = 0.7f32;
        let y = crate::pose::Yaw::from_angle(t);
        let v = [0.3, 1.0, -0.4];
        let a = rotate(yaw(t), v);
        let b = y.apply(v);
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() < 1e-6);
        }
        assert!((heading(yaw(t)) - t).abs() < 1e-6);
    }

    #[test]
    fn slerp_ends_and_scale() {
        let q = normalize([0.8, 0.1, 0.5, -0.2]);
        let s = slerp(IDENTITY, q, 1.0);
        assert!(dot(s, q) > 0.99999);
        assert!((angle(scale(q, 0.5)) - 0.5 * angle(q)).abs() < 1e-5);
        assert!(dot(slerp(q, [-q[0], -q[1], -q[2], -q[3]], 0.5), q).abs() > 0.99999);
    }
}
