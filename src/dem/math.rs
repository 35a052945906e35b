//! One source for 2D and 3D: the dimension is a type parameter (`D2`, `D3`), as rapier's `math` module
//! aliases its vector types per build. We chose a generic parameter over rapier's two-crate features so that one
//! binary reads `dimension = 2` or `3` from a scenario and both are tested in one `cargo test`.
//!
//! Conventions: `V` is a position-like vector, `A` the angular vector (one component in 2D: rotation about z;
//! three in 3D), `Q` the orientation (an angle in 2D, a unit quaternion in 3D).

use nalgebra::{SVector, UnitQuaternion, Vector1};
use serde::{de::DeserializeOwned, Serialize};
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// Operations shared by position-like and angular vectors.
pub trait VecN:
    Copy
    + Debug
    + PartialEq
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<f64, Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + Serialize
    + DeserializeOwned
{
    const LEN: usize;
    fn zero() -> Self;
    fn dot(&self, o: &Self) -> f64;
    fn get(&self, i: usize) -> f64;
    fn set(&mut self, i: usize, v: f64);
    fn norm_sq(&self) -> f64 {
        self.dot(self)
    }
    fn norm(&self) -> f64 {
        self.norm_sq().sqrt()
    }
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    fn from_slice(s: &[f64]) -> Self {
        Self::from_fn(|i| s[i])
    }
    fn to_vec(&self) -> Vec<f64> {
        (0..Self::LEN).map(|i| self.get(i)).collect()
    }
    /// Component-wise map.
    fn map_c(&self, mut f: impl FnMut(usize, f64) -> f64) -> Self {
        Self::from_fn(|i| f(i, self.get(i)))
    }
}

impl<const N: usize> VecN for SVector<f64, N> {
    const LEN: usize = N;
    #[inline]
    fn zero() -> Self {
        Self::zeros()
    }
    #[inline]
    fn dot(&self, o: &Self) -> f64 {
        nalgebra::Matrix::dot(self, o)
    }
    #[inline]
    fn get(&self, i: usize) -> f64 {
        self[i]
    }
    #[inline]
    fn set(&mut self, i: usize, v: f64) {
        self[i] = v
    }
    #[inline]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        Self::from_fn(|i, _| f(i))
    }
}

/// A spatial dimension: 2 (discs) or 3 (spheres).
pub trait Dim: Copy + Clone + Debug + Default + Send + Sync + 'static {
    const N: usize;
    type V: VecN;
    type A: VecN;
    type Q: Copy + Debug + Send + Sync + Serialize + DeserializeOwned + 'static;

    /// ω × r (velocity of a point at arm r on a body spinning at ω).
    fn cross_av(w: &Self::A, r: &Self::V) -> Self::V;
    /// r × f (torque of force f at arm r).
    fn cross_vv(r: &Self::V, f: &Self::V) -> Self::A;
    /// Split an angular vector into the twist part along the unit normal n (returned as a scalar) and the
    /// bending part normal to it. 2D: no twist; the whole rotation is bending.
    fn split_twist(a: &Self::A, n: &Self::V) -> (f64, Self::A);
    /// The angular vector of magnitude `t` along the unit normal n (3D); zero in 2D.
    fn along_normal(t: f64, n: &Self::V) -> Self::A;
    fn q_identity() -> Self::Q;
    fn integrate_q(q: &Self::Q, w: &Self::A, dt: f64) -> Self::Q;
    /// Orientation as an angle (2D) or rotation vector (3D), for output.
    fn q_to_vec(q: &Self::Q) -> Vec<f64>;
}

#[derive(Copy, Clone, Debug, Default)]
pub struct D2;
#[derive(Copy, Clone, Debug, Default)]
pub struct D3;

pub type Vec2 = SVector<f64, 2>;
pub type Vec3 = SVector<f64, 3>;

impl Dim for D2 {
    const N: usize = 2;
    type V = Vec2;
    type A = Vector1<f64>;
    type Q = f64;

    #[inline]
    fn cross_av(w: &Self::A, r: &Self::V) -> Self::V {
        Vec2::new(-w[0] * r[1], w[0] * r[0])
    }
    #[inline]
    fn cross_vv(r: &Self::V, f: &Self::V) -> Self::A {
        Vector1::new(r[0] * f[1] - r[1] * f[0])
    }
    #[inline]
    fn split_twist(a: &Self::A, _n: &Self::V) -> (f64, Self::A) {
        (0.0, *a)
    }
    #[inline]
    fn along_normal(_t: f64, _n: &Self::V) -> Self::A {
        Vector1::new(0.0)
    }
    fn q_identity() -> f64 {
        0.0
    }
    #[inline]
    fn integrate_q(q: &f64, w: &Self::A, dt: f64) -> f64 {
        q + w[0] * dt
    }
    fn q_to_vec(q: &f64) -> Vec<f64> {
        vec![*q]
    }
}

impl Dim for D3 {
    const N: usize = 3;
    type V = Vec3;
    type A = Vec3;
    type Q = UnitQuaternion<f64>;

    #[inline]
    fn cross_av(w: &Self::A, r: &Self::V) -> Self::V {
        w.cross(r)
    }
    #[inline]
    fn cross_vv(r: &Self::V, f: &Self::V) -> Self::A {
        r.cross(f)
    }
    #[inline]
    fn split_twist(a: &Self::A, n: &Self::V) -> (f64, Self::A) {
        let t = a.dot(n);
        (t, a - n * t)
    }
    #[inline]
    fn along_normal(t: f64, n: &Self::V) -> Self::A {
        n * t
    }
    fn q_identity() -> Self::Q {
        UnitQuaternion::identity()
    }
    #[inline]
    fn integrate_q(q: &Self::Q, w: &Self::A, dt: f64) -> Self::Q {
        // q̇ = ½ (0, ω) q, one explicit step then renormalised: second-order accurate in ωΔt, which is tiny
        // at DEM timesteps, and free of trigonometric calls.
        let h = 0.5 * dt;
        let qi = q.quaternion();
        let dq = nalgebra::Quaternion::new(0.0, w[0] * h, w[1] * h, w[2] * h) * qi;
        UnitQuaternion::new_normalize(qi + dq)
    }
    fn q_to_vec(q: &Self::Q) -> Vec<f64> {
        let v = q.scaled_axis();
        vec![v[0], v[1], v[2]]
    }
}

/// Rotate a vector lying in the old tangent plane into the plane normal to `n`, keeping its length
/// (the contact-plane quantities of a contact turn with the contact).
#[inline]
pub fn project_keep_norm<V: VecN>(v: V, n: &V) -> V {
    let old = v.norm_sq();
    if old == 0.0 {
        return v;
    }
    let p = v - *n * v.dot(n);
    let new = p.norm_sq();
    if new == 0.0 {
        return V::zero();
    }
    p * (old / new).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cross_products_agree_between_dims() {
        // 2D cross of the in-plane vectors equals the z-component of the 3D cross.
        let r2 = Vec2::new(0.3, -0.7);
        let f2 = Vec2::new(1.1, 0.4);
        let r3 = Vec3::new(0.3, -0.7, 0.0);
        let f3 = Vec3::new(1.1, 0.4, 0.0);
        assert_eq!(D2::cross_vv(&r2, &f2)[0], D3::cross_vv(&r3, &f3)[2]);
        let w2 = Vector1::new(2.0);
        let w3 = Vec3::new(0.0, 0.0, 2.0);
        let a = D2::cross_av(&w2, &r2);
        let b = D3::cross_av(&w3, &r3);
        assert_eq!((a[0], a[1]), (b[0], b[1]));
    }

    #[test]
    fn projection_keeps_length() {
        let n = Vec3::new(0.0, 0.0, 1.0);
        let v = Vec3::new(3.0, 0.0, 4.0);
        let p = project_keep_norm(v, &n);
        assert!((p.norm() - 5.0).abs() < 1e-12);
        assert_eq!(p[2], 0.0);
    }

    #[test]
    fn orientation_follows_a_steady_spin() {
        // 1 rad/s about z for 1 s in 1e5 steps: the angle must be 1 rad (to 1e-6).
        let w = Vec3::new(0.0, 0.0, 1.0);
        let mut q = D3::q_identity();
        for _ in 0..100_000 {
            q = D3::integrate_q(&q, &w, 1e-5);
        }
        assert!((q.angle() - 1.0).abs() < 1e-6, "{}", q.angle());
    }
}
