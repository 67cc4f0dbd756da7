//! The environment light: radiance arriving from infinitely far away, constant or from a
//! latitude–longitude map.
//!
//! Map convention: direction (x, y, z) has θ = acos(y) from +y (up) and φ = atan2(z, x),
//! and looks up u = φ / 2π (wrapped into [0, 1)), v = θ / π, with v = 0 the map's top row.
//! Each texel is constant over its (u, v) cell (a box filter), which is what makes the
//! importance-sampling density exactly proportional to what `eval` returns: texels are
//! sampled in proportion to luminance · sin θ (the cell's solid angle), and the density per
//! solid angle is pdf(u, v) / (2π² sin θ).

use crate::light::distribution::Distribution2D;
use crate::light::lights::luminance;
use crate::sampling::warp::uniform_sphere;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// A latitude–longitude radiance map with its sampling distribution.
#[derive(Clone, Debug)]
pub struct EnvironmentMap {
    width: usize,
    height: usize,
    texels: Vec<Vec3>,
    distribution: Distribution2D,
}

/// Radiance from infinitely far away.
#[derive(Clone, Debug)]
pub enum Environment {
    /// The same radiance from every direction.
    Constant(Vec3),
    /// A latitude–longitude map.
    Map(EnvironmentMap),
}

/// A direction sampled towards the environment.
#[derive(Clone, Copy, Debug)]
pub struct EnvironmentSample {
    /// Unit direction towards the environment.
    pub direction: Vec3,
    /// Radiance arriving from it.
    pub radiance: Vec3,
    /// Density per solid angle.
    pub pdf: f32,
}

/// Why an environment map cannot be used.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EnvironmentError {
    /// The texel count is not width × height, or the map is empty.
    #[error("environment map of {0}x{1} needs {2} texels, got {3}")]
    Size(usize, usize, usize, usize),
    /// A texel is negative, NaN or infinite.
    #[error("environment map texel {0} is negative, NaN or infinite")]
    BadTexel(usize),
}

impl EnvironmentMap {
    /// A map of `width` × `height` texels, row-major from the top row.
    pub fn new(width: usize, height: usize, texels: Vec<Vec3>) -> Result<Self, EnvironmentError> {
        if width == 0 || height == 0 || texels.len() != width * height {
            return Err(EnvironmentError::Size(
                width,
                height,
                width * height,
                texels.len(),
            ));
        }
        if let Some(i) = texels
            .iter()
            .position(|t| !t.is_finite() || t.min_element() < 0.0)
        {
            return Err(EnvironmentError::BadTexel(i));
        }
        let weights: Vec<f32> = texels
            .iter()
            .enumerate()
            .map(|(i, t)| luminance(*t) * (PI * ((i / width) as f32 + 0.5) / height as f32).sin())
            .collect();
        let distribution = Distribution2D::new(&weights, width, height);
        Ok(Self {
            width,
            height,
            texels,
            distribution,
        })
    }

    fn uv(direction: Vec3) -> [f32; 2] {
        // atan2 rather than acos(y): near the poles cos θ rounds to ±1 in f32 (for θ below
        // about 3.5e-4), which would put sampled directions exactly on the pole, sin θ = 0.
        let theta = (direction.x * direction.x + direction.z * direction.z)
            .sqrt()
            .atan2(direction.y);
        let phi = direction.z.atan2(direction.x);
        let u = (phi / (2.0 * PI)).rem_euclid(1.0);
        [
            u.min(1.0 - f32::EPSILON),
            (theta / PI).clamp(0.0, 1.0 - f32::EPSILON),
        ]
    }

    fn texel(&self, uv: [f32; 2]) -> Vec3 {
        let x = ((uv[0] * self.width as f32) as usize).min(self.width - 1);
        let y = ((uv[1] * self.height as f32) as usize).min(self.height - 1);
        self.texels[y * self.width + x]
    }
}

/// The direction of map coordinates (u, v).
fn direction_of(uv: [f32; 2]) -> (Vec3, f32) {
    let (sin_t, cos_t) = (PI * uv[1]).sin_cos();
    let (sin_p, cos_p) = (2.0 * PI * uv[0]).sin_cos();
    (Vec3::new(sin_t * cos_p, cos_t, sin_t * sin_p), sin_t)
}

impl Environment {
    /// Radiance arriving from direction `direction` (unit, pointing away from the scene).
    #[inline(always)]
    pub fn eval(&self, direction: Vec3) -> Vec3 {
        match self {
            Environment::Constant(radiance) => *radiance,
            Environment::Map(map) => map.texel(EnvironmentMap::uv(direction)),
        }
    }

    /// Density per solid angle with which [`Environment::sample`] returns `direction`.
    #[inline(always)]
    pub fn pdf(&self, direction: Vec3) -> f32 {
        match self {
            Environment::Constant(_) => 1.0 / (4.0 * PI),
            Environment::Map(map) => {
                let uv = EnvironmentMap::uv(direction);
                let sin_t = (PI * uv[1]).sin();
                if sin_t <= 0.0 {
                    0.0
                } else {
                    map.distribution.pdf(uv) / (2.0 * PI * PI * sin_t)
                }
            }
        }
    }

    /// A direction towards the environment: uniform over the sphere for a constant one,
    /// in proportion to luminance · sin θ for a map.
    #[inline(always)]
    pub fn sample(&self, u: Vec2) -> EnvironmentSample {
        match self {
            Environment::Constant(radiance) => EnvironmentSample {
                direction: uniform_sphere(u),
                radiance: *radiance,
                pdf: 1.0 / (4.0 * PI),
            },
            Environment::Map(map) => {
                let (uv, _) = map.distribution.sample([u.x, u.y]);
                let (direction, _) = direction_of(uv);
                // Radiance and density from the direction, exactly as a BSDF-sampled ray
                // that escapes that way is scored: on a texel boundary the round trip
                // through the direction may land in the neighbouring texel.
                EnvironmentSample {
                    direction,
                    radiance: self.eval(direction),
                    pdf: self.pdf(direction),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_lookup_round_trips_through_directions() {
        let texels: Vec<Vec3> = (0..8 * 4).map(|i| Vec3::splat(i as f32)).collect();
        let map = Environment::Map(EnvironmentMap::new(8, 4, texels).expect("valid"));
        // Up is the top row, down the bottom one.
        assert!(map.eval(Vec3::Y).x < 8.0);
        assert!(map.eval(Vec3::NEG_Y).x >= 24.0);
        for i in 0..100 {
            let u = Vec2::new((i as f32 * 0.618).fract(), (i as f32 * 0.37).fract());
            let s = map.sample(u);
            assert!((s.direction.length() - 1.0).abs() < 1e-5);
            assert_eq!(s.radiance, map.eval(s.direction));
            assert!((s.pdf - map.pdf(s.direction)).abs() <= 1e-3 * s.pdf.max(1e-6));
        }
    }

    #[test]
    fn bad_maps_are_refused() {
        assert!(EnvironmentMap::new(2, 2, vec![Vec3::ONE; 3]).is_err());
        assert!(EnvironmentMap::new(1, 1, vec![Vec3::new(1.0, f32::NAN, 0.0)]).is_err());
        assert!(EnvironmentMap::new(1, 1, vec![Vec3::new(1.0, -1.0, 0.0)]).is_err());
    }
}
