//! The emitting triangles and how next-event estimation samples them.
//!
//! As in the lecture, a point is sampled uniformly on an emitting triangle (density 1/area of
//! that triangle). The triangle is picked in proportion to its power, luminance(Le) · area,
//! so that a scene of many lights spends its shadow rays where the light is; with one
//! emission (the Cornell box, or any scene with a single light material) that is the
//! lecture's choice in proportion to area, and the point's density is exactly 1/A.

use crate::surface::{SurfacePoint, point_from_barycentric};
use crate::warp::uniform_triangle;
use glam::{Vec2, Vec3};

/// One emitting triangle, stored for sampling.
#[derive(Clone, Copy, Debug)]
pub struct LightTriangle {
    /// The triangle's vertices, in its original winding.
    pub vertices: [Vec3; 3],
    /// Unit normal of the emitting side (the counter-clockwise winding normal).
    pub normal: Vec3,
    /// Emitted radiance, the same in every direction of the emitting side.
    pub emission: Vec3,
}

/// A point sampled on an emitter.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// The point, with its rounding-error bound (shadow rays leave it by that much).
    pub point: SurfacePoint,
    /// The point's position.
    pub position: Vec3,
    /// Unit normal of the emitting side at the point.
    pub normal: Vec3,
    /// Radiance emitted from the point towards the emitting side.
    pub emission: Vec3,
    /// Density per unit area with which this point was sampled.
    pub pdf_area: f32,
}

/// Relative luminance of linear Rec. 709 RGB: the weight of a colour's power.
#[inline(always)]
pub fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// All emitters of a scene with the distribution that picks among them.
#[derive(Clone, Debug, Default)]
pub struct Lights {
    triangles: Vec<LightTriangle>,
    /// Normalised cumulative powers: `cdf[i]` is the share of power of triangles `0..=i`.
    cdf: Vec<f32>,
    total_area: f32,
    /// Σ luminance(Le) · area over all emitting triangles.
    total_power: f32,
}

impl Lights {
    /// Collects `triangles` (each with non-zero area and emission) into a sampling
    /// distribution.
    pub fn new(triangles: Vec<LightTriangle>) -> Self {
        let areas: Vec<f64> = triangles
            .iter()
            .map(|t| f64::from(triangle_area(t.vertices)))
            .collect();
        let powers: Vec<f64> = triangles
            .iter()
            .zip(&areas)
            .map(|(t, a)| f64::from(luminance(t.emission)) * a)
            .collect();
        let total_power: f64 = powers.iter().sum();
        let mut running = 0.0f64;
        let mut cdf: Vec<f32> = powers
            .iter()
            .map(|p| {
                running += p;
                (running / total_power) as f32
            })
            .collect();
        if let Some(last) = cdf.last_mut() {
            *last = 1.0;
        }
        Self {
            triangles,
            cdf,
            total_area: areas.iter().sum::<f64>() as f32,
            total_power: total_power as f32,
        }
    }

    /// Density per unit area of sampling a point on an emitting triangle of radiance
    /// `emission`: P(triangle) / area = (luminance · area / total power) / area.
    #[inline(always)]
    pub fn area_pdf(&self, emission: Vec3) -> f32 {
        luminance(emission) / self.total_power
    }

    /// Whether the scene has no emitter.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Number of emitting triangles.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// Total emitting area A (a sampled point's density is 1/A when all emitters emit alike).
    pub fn total_area(&self) -> f32 {
        self.total_area
    }

    /// The emitting triangles.
    pub fn triangles(&self) -> &[LightTriangle] {
        &self.triangles
    }

    /// The emitting triangle that `u_select` picks, in proportion to power.
    ///
    /// # Panics
    /// If there are no emitters; the world refuses such scenes.
    #[inline(always)]
    pub fn select(&self, u_select: f32) -> usize {
        // One emitter needs no selection; one well-predicted test per sample skips the walk.
        if self.triangles.len() == 1 {
            0
        } else {
            self.cdf
                .partition_point(|&c| c <= u_select)
                .min(self.triangles.len() - 1)
        }
    }

    /// Σ luminance(Le) · area over all emitting triangles ([`Self::area_pdf`]'s denominator).
    pub fn total_power(&self) -> f32 {
        self.total_power
    }

    /// A point on the emitters: triangle chosen by `u_select` in proportion to power, point
    /// uniform on it by `u_point`, with its density per unit area.
    ///
    /// # Panics
    /// If there are no emitters; the world refuses such scenes.
    #[inline(always)]
    pub fn sample(&self, u_select: f32, u_point: Vec2) -> LightSample {
        let light = &self.triangles[self.select(u_select)];
        let b = uniform_triangle(u_point);
        let point = point_from_barycentric(light.vertices, b.x, b.y);
        LightSample {
            point,
            position: point.position,
            normal: light.normal,
            emission: light.emission,
            pdf_area: self.area_pdf(light.emission),
        }
    }
}

/// Area of the triangle with vertices `v`.
pub fn triangle_area(v: [Vec3; 3]) -> f32 {
    0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri(scale: f32) -> LightTriangle {
        LightTriangle {
            vertices: [Vec3::ZERO, Vec3::X * scale, Vec3::Y * scale],
            normal: Vec3::Z,
            emission: Vec3::splat(scale),
        }
    }

    #[test]
    fn selection_is_proportional_to_power() {
        // Areas 0.5 and 4.5, radiance 1 and 3: powers 0.5 and 13.5, so the second is chosen
        // for u >= 0.5 / 14.
        let lights = Lights::new(vec![tri(1.0), tri(3.0)]);
        assert!((lights.total_area() - 5.0).abs() < 1e-6);
        assert_eq!(
            lights.sample(0.03, Vec2::splat(0.3)).emission,
            Vec3::splat(1.0)
        );
        assert_eq!(
            lights.sample(0.04, Vec2::splat(0.3)).emission,
            Vec3::splat(3.0)
        );
        assert_eq!(
            lights.sample(0.999_999, Vec2::splat(0.3)).emission,
            Vec3::splat(3.0)
        );
        // Density per area: P(triangle) / area, integrating to 1 over both triangles.
        let p1 = lights.sample(0.0, Vec2::splat(0.3)).pdf_area;
        let p2 = lights.sample(0.5, Vec2::splat(0.3)).pdf_area;
        assert!((p1 * 0.5 + p2 * 4.5 - 1.0).abs() < 1e-6);
        assert!((p1 - 0.5 / 14.0 / 0.5).abs() < 1e-6);
    }
}
