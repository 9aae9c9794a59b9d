//! Lanes: the number types the slot models are written over, so that one copy of each model
//! serves both kernels.
//!
//! A slot model (`normal::hertz`, `tangential::mindlin`, `rolling::epsd2`, `cohesion::sjkr_force`)
//! is a generic function over `L: Lane`. With `L = f64` (vectors `glam::DVec3`) it is the scalar
//! law of [`crate::contact_sphere_sphere`] and [`crate::contact_sphere_wall`]; with `L = F4`
//! (vectors [`V4`]) it evaluates four contacts at once for [`crate::batch`]. Every operation of
//! [`F4`] is the `f64` operation lane by lane, and no operation is fused (no FMA), so both give
//! the same bits when the model performs its operations in the same order, as one copy does.
//!
//! [`F4`]'s operations are written as explicit four-wide vector operations (the `wide` crate's
//! `f64x4`). Built for AVX (the workspace builds for `x86-64-v3`, see `.cargo/config.toml`) each
//! is one 256-bit instruction; built for an older processor each is two 128-bit ones. Written
//! lane by lane instead, the compiler had re-vectorised the kernel only in part: half its
//! arithmetic ran in 128-bit halves or one lane at a time, and the settle case took 20 % more
//! instructions than it does now. Only the operations implemented here may be used: `wide`'s `mul_add` and its
//! transcendental functions fuse or approximate under FMA, and would break the bit identity
//! with the scalar law.
//!
//! A branch that differs between contacts is written [`Lane::branch`]: the scalar type takes one
//! side, as an `if` does (a sticking contact computes no square root), while the lanes compute
//! both sides and select lane by lane. Each side is the same expression either way, so the
//! choice does not change a bit.

use glam::DVec3;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// Number of contacts a four-lane kernel evaluates together.
pub const LANES: usize = 4;

/// Values that can be chosen between by a mask of [`Lane`] comparisons.
pub trait Select<M>: Sized {
    /// `if mask { a } else { b }`, lane by lane.
    fn select(mask: M, a: Self, b: Self) -> Self;
}

/// A number type of the contact law: `f64`, or [`F4`] for four contacts at once.
pub trait Lane:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// The result of a comparison: `bool`, or one per lane.
    type Mask: Copy;
    /// The 3-vector over this lane type.
    type Vec3: Vec3Lane<Lane = Self> + Select<Self::Mask>;

    /// The value `x` in every lane.
    fn splat(x: f64) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// `self > o`.
    fn gt(self, o: Self) -> Self::Mask;
    /// `self < o`.
    fn lt(self, o: Self) -> Self::Mask;
    /// `if mask { a } else { b }`.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
    /// `if mask { if_true() } else { if_false() }`: the scalar type evaluates one side only; a
    /// lane type evaluates both and selects lane by lane.
    fn branch<T: Select<Self::Mask>>(mask: Self::Mask, if_true: impl FnOnce() -> T, if_false: impl FnOnce() -> T) -> T;
}

/// A 3-vector over a [`Lane`] type, with glam's operation order.
pub trait Vec3Lane: Copy + Add<Output = Self> + Sub<Output = Self> + Neg<Output = Self> {
    /// The component type.
    type Lane: Lane<Vec3 = Self>;
    /// The zero vector.
    const ZERO: Self;
    /// `self * s`, component by component.
    fn scale(self, s: Self::Lane) -> Self;
    /// `self / s`, component by component.
    fn div_lanes(self, s: Self::Lane) -> Self;
    /// Dot product in glam's order `(x·x + y·y) + z·z`.
    fn dot(self, o: Self) -> Self::Lane;
    /// Cross product in glam's order.
    fn cross(self, o: Self) -> Self;
}

impl<M: Copy, A: Select<M>, B: Select<M>> Select<M> for (A, B) {
    #[inline(always)]
    fn select(mask: M, a: Self, b: Self) -> Self {
        (A::select(mask, a.0, b.0), B::select(mask, a.1, b.1))
    }
}

impl Select<bool> for f64 {
    #[inline(always)]
    fn select(mask: bool, a: f64, b: f64) -> f64 {
        if mask {
            a
        } else {
            b
        }
    }
}

impl Select<bool> for DVec3 {
    #[inline(always)]
    fn select(mask: bool, a: DVec3, b: DVec3) -> DVec3 {
        if mask {
            a
        } else {
            b
        }
    }
}

impl Lane for f64 {
    type Mask = bool;
    type Vec3 = DVec3;

    #[inline(always)]
    fn splat(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    #[inline(always)]
    fn gt(self, o: f64) -> bool {
        self > o
    }
    #[inline(always)]
    fn lt(self, o: f64) -> bool {
        self < o
    }
    #[inline(always)]
    fn select(mask: bool, a: f64, b: f64) -> f64 {
        Select::select(mask, a, b)
    }
    #[inline(always)]
    fn branch<T: Select<bool>>(mask: bool, if_true: impl FnOnce() -> T, if_false: impl FnOnce() -> T) -> T {
        if mask {
            if_true()
        } else {
            if_false()
        }
    }
}

impl Vec3Lane for DVec3 {
    type Lane = f64;
    const ZERO: DVec3 = DVec3::ZERO;

    #[inline(always)]
    fn scale(self, s: f64) -> DVec3 {
        self * s
    }
    #[inline(always)]
    fn div_lanes(self, s: f64) -> DVec3 {
        self / s
    }
    #[inline(always)]
    fn dot(self, o: DVec3) -> f64 {
        DVec3::dot(self, o)
    }
    #[inline(always)]
    fn cross(self, o: DVec3) -> DVec3 {
        DVec3::cross(self, o)
    }
}

/// Four `f64` lanes. Its arithmetic is IEEE lane by lane: the same bits as four `f64` operations.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct F4(pub [f64; LANES]);

macro_rules! f4_binary {
    ($trait:ident, $method:ident, $op:tt) => {
        impl $trait for F4 {
            type Output = F4;
            #[inline(always)]
            fn $method(self, o: F4) -> F4 {
                F4((wide::f64x4::new(self.0) $op wide::f64x4::new(o.0)).to_array())
            }
        }
    };
}
f4_binary!(Add, add, +);
f4_binary!(Sub, sub, -);
f4_binary!(Mul, mul, *);
f4_binary!(Div, div, /);

impl Neg for F4 {
    type Output = F4;
    #[inline(always)]
    fn neg(self) -> F4 {
        F4((wide::f64x4::new(self.0) ^ wide::f64x4::splat(-0.0)).to_array())
    }
}

/// The result of a comparison of [`F4`] lanes: all bits set in a lane where it holds, none where
/// it does not (the layout of the processor's vector compares, so that a select is one blend).
/// Every lane is all ones or all zeros: the field is private and only the comparisons make one,
/// since a blend looks at the top bit of a lane alone and any other pattern would select
/// differently from [`M4::lane`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct M4([u64; LANES]);

impl M4 {
    /// Whether the comparison holds in lane `l`.
    #[inline(always)]
    pub fn lane(self, l: usize) -> bool {
        self.0[l] != 0
    }
}

impl Select<M4> for F4 {
    #[inline(always)]
    fn select(mask: M4, a: F4, b: F4) -> F4 {
        let m = wide::f64x4::new(mask.0.map(f64::from_bits));
        F4(m.blend(wide::f64x4::new(a.0), wide::f64x4::new(b.0)).to_array())
    }
}

impl F4 {
    /// All lanes equal to `x`.
    #[inline(always)]
    pub fn splat(x: f64) -> F4 {
        F4([x; LANES])
    }
}

impl Lane for F4 {
    type Mask = M4;
    type Vec3 = V4;

    #[inline(always)]
    fn splat(x: f64) -> F4 {
        F4::splat(x)
    }
    #[inline(always)]
    fn sqrt(self) -> F4 {
        F4(wide::f64x4::new(self.0).sqrt().to_array())
    }
    #[inline(always)]
    fn abs(self) -> F4 {
        F4(wide::f64x4::new(self.0).abs().to_array())
    }
    #[inline(always)]
    fn gt(self, o: F4) -> M4 {
        M4(wide::CmpGt::cmp_gt(wide::f64x4::new(self.0), wide::f64x4::new(o.0)).to_array().map(f64::to_bits))
    }
    #[inline(always)]
    fn lt(self, o: F4) -> M4 {
        M4(wide::CmpLt::cmp_lt(wide::f64x4::new(self.0), wide::f64x4::new(o.0)).to_array().map(f64::to_bits))
    }
    #[inline(always)]
    fn select(mask: M4, a: F4, b: F4) -> F4 {
        Select::select(mask, a, b)
    }
    #[inline(always)]
    fn branch<T: Select<M4>>(mask: M4, if_true: impl FnOnce() -> T, if_false: impl FnOnce() -> T) -> T {
        T::select(mask, if_true(), if_false())
    }
}

/// Four 3-vectors, one per lane (structure of arrays).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct V4 {
    /// x components.
    pub x: F4,
    /// y components.
    pub y: F4,
    /// z components.
    pub z: F4,
}

impl Add for V4 {
    type Output = V4;
    #[inline(always)]
    fn add(self, o: V4) -> V4 {
        V4 { x: self.x + o.x, y: self.y + o.y, z: self.z + o.z }
    }
}
impl Sub for V4 {
    type Output = V4;
    #[inline(always)]
    fn sub(self, o: V4) -> V4 {
        V4 { x: self.x - o.x, y: self.y - o.y, z: self.z - o.z }
    }
}
impl Neg for V4 {
    type Output = V4;
    #[inline(always)]
    fn neg(self) -> V4 {
        V4 { x: -self.x, y: -self.y, z: -self.z }
    }
}

impl Select<M4> for V4 {
    #[inline(always)]
    fn select(mask: M4, a: V4, b: V4) -> V4 {
        V4 { x: Select::select(mask, a.x, b.x), y: Select::select(mask, a.y, b.y), z: Select::select(mask, a.z, b.z) }
    }
}

impl Vec3Lane for V4 {
    type Lane = F4;
    const ZERO: V4 = V4 { x: F4([0.0; LANES]), y: F4([0.0; LANES]), z: F4([0.0; LANES]) };

    #[inline(always)]
    fn scale(self, s: F4) -> V4 {
        V4 { x: self.x * s, y: self.y * s, z: self.z * s }
    }
    #[inline(always)]
    fn div_lanes(self, s: F4) -> V4 {
        V4 { x: self.x / s, y: self.y / s, z: self.z / s }
    }
    #[inline(always)]
    fn dot(self, o: V4) -> F4 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    fn cross(self, o: V4) -> V4 {
        V4 { x: self.y * o.z - o.y * self.z, y: self.z * o.x - o.z * self.x, z: self.x * o.y - o.x * self.y }
    }
}

impl V4 {
    /// Writes lane `l` of each component.
    #[inline(always)]
    pub fn set(&mut self, l: usize, v: [f64; 3]) {
        self.x.0[l] = v[0];
        self.y.0[l] = v[1];
        self.z.0[l] = v[2];
    }
    /// Lane `l` as `[x, y, z]`.
    #[inline(always)]
    pub fn get(&self, l: usize) -> [f64; 3] {
        [self.x.0[l], self.y.0[l], self.z.0[l]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values whose bits an operation can get wrong: signed zeros, subnormals, infinities, NaN.
    const AWKWARD: [f64; 12] =
        [0.0, -0.0, 1.0, -1.5, 1e-310, -1e-310, 3.0e300, f64::INFINITY, f64::NEG_INFINITY, f64::NAN, 0.1, 7.25];

    fn quads() -> impl Iterator<Item = (F4, F4)> {
        (0..AWKWARD.len()).map(|k| {
            let a = F4(std::array::from_fn(|l| AWKWARD[(k + l) % AWKWARD.len()]));
            let b = F4(std::array::from_fn(|l| AWKWARD[(k * 5 + 3 * l + 1) % AWKWARD.len()]));
            (a, b)
        })
    }

    fn bits(v: F4) -> [u64; LANES] {
        v.0.map(f64::to_bits)
    }

    #[test]
    fn every_lane_operation_has_the_bits_of_the_scalar_operation() {
        for (a, b) in quads() {
            let lanes = |f: fn(f64, f64) -> f64| F4(std::array::from_fn(|l| f(a.0[l], b.0[l])));
            assert_eq!(bits(a + b), bits(lanes(|x, y| x + y)));
            assert_eq!(bits(a - b), bits(lanes(|x, y| x - y)));
            assert_eq!(bits(a * b), bits(lanes(|x, y| x * y)));
            assert_eq!(bits(a / b), bits(lanes(|x, y| x / y)));
            assert_eq!(bits(-a), bits(lanes(|x, _| -x)));
            assert_eq!(bits(Lane::sqrt(a)), bits(lanes(|x, _| x.sqrt())));
            assert_eq!(bits(Lane::abs(a)), bits(lanes(|x, _| x.abs())));
            let gt = Lane::gt(a, b);
            let lt = Lane::lt(a, b);
            let chosen = <F4 as Lane>::select(gt, a, b);
            let other = <F4 as Lane>::select(lt, a, b);
            for l in 0..LANES {
                assert_eq!(gt.lane(l), a.0[l] > b.0[l]);
                assert_eq!(lt.lane(l), a.0[l] < b.0[l]);
                let want = if a.0[l] > b.0[l] { a.0[l] } else { b.0[l] };
                assert_eq!(chosen.0[l].to_bits(), want.to_bits());
                let want = if a.0[l] < b.0[l] { a.0[l] } else { b.0[l] };
                assert_eq!(other.0[l].to_bits(), want.to_bits());
            }
        }
    }
}
