//! glam's `Vec3` arithmetic over eight lanes, for the kernels that run eight vertices at
//! once ([`crate::stage::shade::nee_lanes`]): every operation rounds as glam's does, in the same
//! order, so a lane's result is bit-identical to the scalar code's.

use glam::Vec3;
use std::ops::{Add, Div, Mul, Neg, Sub};
use wide::f32x8;

/// Eight lanes of a 3-vector, with the arithmetic of glam's `Vec3` (same order, same
/// roundings).
#[derive(Clone, Copy)]
pub struct Lanes3 {
    /// The x coordinates.
    pub x: f32x8,
    /// The y coordinates.
    pub y: f32x8,
    /// The z coordinates.
    pub z: f32x8,
}

impl Lanes3 {
    /// Lane `i` holds `f(i)`.
    #[inline(always)]
    pub fn from_fn(f: impl Fn(usize) -> Vec3) -> Self {
        let v: [Vec3; 8] = std::array::from_fn(f);
        Self {
            x: f32x8::from(v.map(|v| v.x)),
            y: f32x8::from(v.map(|v| v.y)),
            z: f32x8::from(v.map(|v| v.z)),
        }
    }

    /// Every lane `v`.
    #[inline(always)]
    pub fn splat(v: Vec3) -> Self {
        Self {
            x: f32x8::splat(v.x),
            y: f32x8::splat(v.y),
            z: f32x8::splat(v.z),
        }
    }
    /// Each lane's vector times that lane's `s` (glam's `Vec3 * f32`).
    #[inline(always)]
    pub fn scale(self, s: f32x8) -> Self {
        Self {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }
    /// Lane-wise component-wise absolute value.
    #[inline(always)]
    pub fn abs(self) -> Self {
        Self {
            x: self.x.abs(),
            y: self.y.abs(),
            z: self.z.abs(),
        }
    }
    /// Lane-wise component-wise maximum (glam's `Vec3::max`, for values that are not NaN).
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        Self {
            x: self.x.max(o.x),
            y: self.y.max(o.y),
            z: self.z.max(o.z),
        }
    }
    /// Lane-wise dot product, summed as glam sums it: (x + y) + z.
    #[inline(always)]
    pub fn dot(self, o: Self) -> f32x8 {
        (self.x * o.x) + (self.y * o.y) + (self.z * o.z)
    }
    /// glam's `max_element`: `if a > b { a } else { b }`, NaNs and all.
    #[inline(always)]
    pub fn max_element(self) -> f32x8 {
        let max = |a: f32x8, b: f32x8| a.simd_gt(b).select(a, b);
        max(max(self.x, self.y), self.z)
    }
    /// `t` in the lanes where `mask` is set, `f` elsewhere.
    #[inline(always)]
    pub fn select(mask: f32x8, t: Self, f: Self) -> Self {
        Self {
            x: mask.select(t.x, f.x),
            y: mask.select(t.y, f.y),
            z: mask.select(t.z, f.z),
        }
    }
    /// The eight lanes as `Vec3`s, for storing a whole group at once.
    #[inline(always)]
    pub fn to_vec3s(&self) -> [Vec3; 8] {
        let (x, y, z) = (self.x.to_array(), self.y.to_array(), self.z.to_array());
        let mut out = [Vec3::ZERO; 8];
        for (lane, v) in out.iter_mut().enumerate() {
            *v = Vec3::new(x[lane], y[lane], z[lane]);
        }
        out
    }
    /// Lane `i` as a `Vec3`.
    #[inline(always)]
    pub fn lane(&self, i: usize) -> Vec3 {
        Vec3::new(
            self.x.as_array()[i],
            self.y.as_array()[i],
            self.z.as_array()[i],
        )
    }
}

/// Lane-wise `a + b`.
impl Add for Lanes3 {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
}

/// Lane-wise `a - b`.
impl Sub for Lanes3 {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
}

/// Lane-wise, component-wise `a * b`.
impl Mul for Lanes3 {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Self {
            x: self.x * o.x,
            y: self.y * o.y,
            z: self.z * o.z,
        }
    }
}

/// Lane-wise `-a`.
impl Neg for Lanes3 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}

/// Each lane's vector divided by that lane's number (glam's `Vec3 / f32`).
impl Div<f32x8> for Lanes3 {
    type Output = Self;
    #[inline(always)]
    fn div(self, s: f32x8) -> Self {
        Self {
            x: self.x / s,
            y: self.y / s,
            z: self.z / s,
        }
    }
}

/// Lanes of `values[start ..]`: the first `live` (1 to 8) hold the values, the rest repeat
/// the last live one, so that lanes past a batch's end compute on valid input and are
/// then ignored.
#[inline(always)]
pub fn load_lanes(values: &[f32], start: usize, live: usize) -> f32x8 {
    let mut v = [0.0f32; 8];
    if live == 8 {
        v.copy_from_slice(&values[start..start + 8]);
    } else {
        for (lane, value) in v.iter_mut().enumerate() {
            *value = values[start + lane.min(live - 1)];
        }
    }
    f32x8::from(v)
}

/// [`load_lanes`] of each coordinate column of a structure-of-arrays batch.
#[inline(always)]
pub fn load_lanes3<const N: usize>(columns: &[[f32; N]; 3], start: usize, live: usize) -> Lanes3 {
    Lanes3 {
        x: load_lanes(&columns[0], start, live),
        y: load_lanes(&columns[1], start, live),
        z: load_lanes(&columns[2], start, live),
    }
}

/// glam's `Vec3::cross`, lane by lane (the same operations in the same order).
#[inline(always)]
pub fn cross(a: Lanes3, b: Lanes3) -> Lanes3 {
    Lanes3 {
        x: a.y * b.z - b.y * a.z,
        y: a.z * b.x - b.z * a.x,
        z: a.x * b.y - b.x * a.y,
    }
}

/// `f32::clamp` lane by lane (a NaN stays NaN).
#[inline(always)]
pub fn clamp(x: f32x8, min: f32x8, max: f32x8) -> f32x8 {
    let x = x.simd_lt(min).select(min, x);
    x.simd_gt(max).select(max, x)
}
