//! The emitters and how next-event estimation samples them.
//!
//! As in the lecture, a point is sampled uniformly on the emitters (density 1/A). The unit
//! of sampling is a *patch*: an emitting triangle, or two emitting triangles of the same
//! radiance that share an edge and together form a parallelogram (a quad light, as the
//! Cornell box's, split in two by its file). A parallelogram is sampled as one
//! piece, the point being `corner + u·e1 + v·e2`, so that the two uniform numbers spread
//! over the whole light: a stratified (Sobol) pair then stratifies the light itself,
//! where picking one of its halves by a third number and warping the pair onto it
//! stratified each half only by chance, and the pick itself is saved. The patch is picked
//! in proportion to its power, luminance(Le) · area (from an alias table, one load per
//! pick: [`crate::light::alias_table`]), so that a scene of many lights spends its shadow rays
//! where the light is; with one emission (the Cornell box, or any
//! scene with a single light material) that is the lecture's choice in proportion to
//! area, and the point's density is exactly 1/A either way.

use crate::geometry::surface::{SurfacePoint, gamma, point_from_barycentric};
use crate::light::alias_table::AliasTable;
use crate::sampling::warp::uniform_triangle;
use glam::{Vec2, Vec3};
use std::collections::HashMap;

/// One emitting triangle, as the scene gives it.
#[derive(Clone, Copy, Debug)]
pub struct LightTriangle {
    /// The triangle's vertices, in its original winding.
    pub vertices: [Vec3; 3],
    /// Unit normal of the emitting side (the counter-clockwise winding normal).
    pub normal: Vec3,
    /// Emitted radiance, the same in every direction of the emitting side.
    pub emission: Vec3,
}

/// One piece of the emitters as next-event estimation samples it: a triangle, or a
/// parallelogram made of two triangles.
#[derive(Clone, Copy, Debug)]
pub struct LightPatch {
    /// A corner and the ends of its two sides: `vertices[1] − vertices[0]` and
    /// `vertices[2] − vertices[0]` span the patch (the triangle's vertices in its winding,
    /// or the parallelogram's corner and its two neighbours).
    pub vertices: [Vec3; 3],
    /// Unit normal of the emitting side.
    pub normal: Vec3,
    /// Emitted radiance, the same in every direction of the emitting side.
    pub emission: Vec3,
    /// Whether the patch is the parallelogram its vertices span rather than their
    /// triangle.
    pub parallelogram: bool,
    /// Per-coordinate distance between the parallelogram's fourth corner as sampling
    /// computes it and the scene's own vertex there (a rounding-level difference, or the
    /// triangles would not have been merged; 0 for a triangle). Sampled points add it to
    /// their error bound, so that shadow rays stop short of the surface the scene holds.
    pub mismatch: Vec3,
}

impl LightPatch {
    /// The barycentrics (b1, b2) of the point that the uniform pair `u` places on the
    /// patch, uniformly over its area: for a parallelogram `u` itself (the point
    /// `vertices[0] + b1·e1 + b2·e2` covers it as `u` covers the unit square).
    #[inline(always)]
    pub fn barycentric(&self, u: Vec2) -> Vec2 {
        if self.parallelogram {
            u
        } else {
            uniform_triangle(u)
        }
    }

    /// The patch's area.
    pub fn area(&self) -> f64 {
        let [v0, v1, v2] = self.vertices.map(|v| v.as_dvec3());
        let twice = (v1 - v0).cross(v2 - v0).length();
        if self.parallelogram {
            twice
        } else {
            0.5 * twice
        }
    }

    fn triangle(t: &LightTriangle) -> Self {
        Self {
            vertices: t.vertices,
            normal: t.normal,
            emission: t.emission,
            parallelogram: false,
            mismatch: Vec3::ZERO,
        }
    }

    /// `a` and `b` as one parallelogram, if they emit alike, share an edge, are wound
    /// alike and their union is a parallelogram up to the rounding of their coordinates.
    fn parallelogram(a: &LightTriangle, b: &LightTriangle) -> Option<Self> {
        if a.emission != b.emission || a.normal.dot(b.normal) <= 0.0 {
            return None;
        }
        let shared = |v: Vec3| b.vertices.contains(&v);
        let (mut own_a, mut common) = (Vec::with_capacity(1), Vec::with_capacity(2));
        for v in a.vertices {
            if shared(v) {
                common.push(v);
            } else {
                own_a.push(v);
            }
        }
        let own_b: Vec<Vec3> = b
            .vertices
            .into_iter()
            .filter(|v| !a.vertices.contains(v))
            .collect();
        let (&[corner], &[p, q], &[far]) = (own_a.as_slice(), common.as_slice(), own_b.as_slice())
        else {
            return None;
        };
        let (e1, e2) = (p - corner, q - corner);
        let sampled_far = corner + (e1 + e2);
        let mismatch = (sampled_far - far).abs();
        // What an exact parallelogram's coordinates become when rounded, and sums of them.
        let rounding = gamma(4) * (corner.abs() + p.abs() + q.abs());
        mismatch.cmple(rounding).all().then_some(Self {
            vertices: [corner, p, q],
            normal: a.normal,
            emission: a.emission,
            parallelogram: true,
            mismatch,
        })
    }
}

/// The patches covering `triangles`: each triangle that shares an edge with another
/// forming a parallelogram with it is merged with the first such, in input order; the
/// rest stay triangles.
fn patches(triangles: &[LightTriangle]) -> Vec<LightPatch> {
    let edge = |a: Vec3, b: Vec3| {
        let (a, b) = (
            a.to_array().map(f32::to_bits),
            b.to_array().map(f32::to_bits),
        );
        if a <= b { [a, b] } else { [b, a] }
    };
    // Each edge of a triangle still unpaired, with that triangle.
    let mut open: HashMap<[[u32; 3]; 2], usize> = HashMap::new();
    let mut merged: Vec<Option<LightPatch>> = vec![None; triangles.len()];
    let mut paired = vec![false; triangles.len()];
    for (i, t) in triangles.iter().enumerate() {
        let [v0, v1, v2] = t.vertices;
        let edges = [edge(v0, v1), edge(v1, v2), edge(v2, v0)];
        for e in &edges {
            let Some(&j) = open.get(e) else { continue };
            if paired[j] {
                continue;
            }
            if let Some(patch) = LightPatch::parallelogram(&triangles[j], t) {
                merged[j] = Some(patch);
                paired[j] = true;
                paired[i] = true;
                break;
            }
        }
        if !paired[i] {
            for e in edges {
                let holder = open.entry(e).or_insert(i);
                if paired[*holder] {
                    *holder = i;
                }
            }
        }
    }
    triangles
        .iter()
        .zip(merged)
        .zip(&paired)
        .filter_map(|((t, merged), &paired)| match merged {
            Some(patch) => Some(patch),
            None => (!paired).then(|| LightPatch::triangle(t)),
        })
        .collect()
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
    patches: Vec<LightPatch>,
    /// The patches' distribution, in proportion to power.
    selection: AliasTable,
    total_area: f32,
    /// Σ luminance(Le) · area over all emitters.
    total_power: f32,
}

impl Lights {
    /// Collects `triangles` (each with non-zero area and emission) into patches and a
    /// sampling distribution over them.
    pub fn new(triangles: Vec<LightTriangle>) -> Self {
        let patches = patches(&triangles);
        let areas: Vec<f64> = patches.iter().map(LightPatch::area).collect();
        let powers: Vec<f64> = patches
            .iter()
            .zip(&areas)
            .map(|(t, a)| f64::from(luminance(t.emission)) * a)
            .collect();
        let total_power: f64 = powers.iter().sum();
        let selection = AliasTable::new(&powers);
        Self {
            patches,
            selection,
            total_area: areas.iter().sum::<f64>() as f32,
            total_power: total_power as f32,
        }
    }

    /// Density per unit area of sampling a point on an emitter of radiance `emission`:
    /// P(patch) / area = (luminance · area / total power) / area.
    #[inline(always)]
    pub fn area_pdf(&self, emission: Vec3) -> f32 {
        luminance(emission) / self.total_power
    }

    /// Whether the scene has no emitter.
    pub fn is_empty(&self) -> bool {
        self.patches.is_empty()
    }

    /// Number of patches sampling chooses among.
    pub fn len(&self) -> usize {
        self.patches.len()
    }

    /// Total emitting area A (a sampled point's density is 1/A when all emitters emit alike).
    pub fn total_area(&self) -> f32 {
        self.total_area
    }

    /// The patches, in the order [`Self::select`] indexes them.
    pub fn patches(&self) -> &[LightPatch] {
        &self.patches
    }

    /// Whether sampling needs the uniform number that picks a patch: not with one patch.
    #[inline(always)]
    pub fn needs_selection(&self) -> bool {
        self.patches.len() > 1
    }

    /// The patch that `u_select` picks, in proportion to power.
    ///
    /// # Panics
    /// If there are no emitters; the world refuses such scenes.
    #[inline(always)]
    pub fn select(&self, u_select: f32) -> usize {
        // One emitter needs no selection; one well-predicted test per sample skips the table.
        if !self.needs_selection() {
            0
        } else {
            self.selection.sample(u_select)
        }
    }

    /// Σ luminance(Le) · area over all emitters ([`Self::area_pdf`]'s denominator).
    pub fn total_power(&self) -> f32 {
        self.total_power
    }

    /// A point on the emitters: patch chosen by `u_select` in proportion to power, point
    /// uniform on it by `u_point`, with its density per unit area.
    ///
    /// # Panics
    /// If there are no emitters; the world refuses such scenes.
    #[inline(always)]
    pub fn sample(&self, u_select: f32, u_point: Vec2) -> LightSample {
        let light = &self.patches[self.select(u_select)];
        let b = light.barycentric(u_point);
        let mut point = point_from_barycentric(light.vertices, b.x, b.y);
        point.error += light.mismatch;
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

    /// The quad `corners` (counter-clockwise about +z) split as an OBJ file splits a face:
    /// (0, 1, 2) and (0, 2, 3).
    fn split_quad(corners: [Vec3; 4], emission: Vec3) -> [LightTriangle; 2] {
        let t = |vertices: [Vec3; 3]| LightTriangle {
            vertices,
            normal: (vertices[1] - vertices[0])
                .cross(vertices[2] - vertices[0])
                .normalize(),
            emission,
        };
        [
            t([corners[0], corners[1], corners[2]]),
            t([corners[0], corners[2], corners[3]]),
        ]
    }

    #[test]
    fn selection_is_proportional_to_power() {
        // Areas 0.5 and 4.5, radiance 1 and 3: powers 0.5 and 13.5, so the first is chosen
        // for 1/28 of the numbers in [0, 1).
        let lights = Lights::new(vec![tri(1.0), tri(3.0)]);
        assert_eq!(lights.len(), 2, "no shared edge: two triangles");
        assert!((lights.total_area() - 5.0).abs() < 1e-6);
        let steps = 1 << 16;
        let first = (0..steps)
            .filter(|&k| {
                let u = k as f32 / steps as f32;
                lights.sample(u, Vec2::splat(0.3)).emission == Vec3::splat(1.0)
            })
            .count();
        assert!(
            (first as f64 / steps as f64 - 0.5 / 14.0).abs() <= 3.0 / steps as f64,
            "{first} of {steps}"
        );
        // Density per area: P(triangle) / area, integrating to 1 over both triangles.
        let p1 = lights.sample(0.0, Vec2::splat(0.3)).pdf_area;
        let p2 = lights.sample(0.5, Vec2::splat(0.3)).pdf_area;
        assert!((p1 * 0.5 + p2 * 4.5 - 1.0).abs() < 1e-6);
        assert!((p1 - 0.5 / 14.0 / 0.5).abs() < 1e-6);
    }

    /// The Cornell box's light: one patch whose unit square maps onto the whole rectangle,
    /// so the pair's stratification is the light's.
    #[test]
    fn a_split_rectangle_is_sampled_as_one_parallelogram() {
        let corners = [
            Vec3::new(-0.23, -0.18, 0.99),
            Vec3::new(0.23, -0.18, 0.99),
            Vec3::new(0.23, 0.2, 0.99),
            Vec3::new(-0.23, 0.2, 0.99),
        ];
        let lights = Lights::new(split_quad(corners, Vec3::splat(17.0)).to_vec());
        assert_eq!(lights.len(), 1);
        assert!(!lights.needs_selection());
        let patch = lights.patches()[0];
        assert!(patch.parallelogram);
        // The fourth corner, as corner + (e1 + e2), is the file's up to an ulp.
        assert!(
            patch.mismatch.max_element() <= 0.2 * f32::EPSILON,
            "{}",
            patch.mismatch
        );
        assert!((f64::from(lights.total_area()) - 0.46 * 0.38).abs() < 1e-6);
        assert!(patch.normal.abs_diff_eq(Vec3::Z, 1e-6));
        // The unit square's corners land on the rectangle's four corners.
        let mut landed: Vec<Vec3> = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]
            .into_iter()
            .map(|u| lights.sample(0.5, Vec2::from(u)).position)
            .collect();
        for corner in corners {
            let nearest = landed
                .iter()
                .position(|p| p.abs_diff_eq(corner, 1e-6))
                .expect("a corner of the square lands on each corner");
            landed.swap_remove(nearest);
        }
        // The density is still 1/A.
        let pdf = lights.sample(0.5, Vec2::splat(0.4)).pdf_area;
        assert!((pdf * lights.total_area() - 1.0).abs() < 1e-5);
    }

    #[test]
    fn only_parallelograms_of_one_emission_and_winding_are_merged() {
        let square = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        let [a, b] = split_quad(square, Vec3::ONE);
        let trapezoid = [square[0], square[1], Vec3::new(0.7, 1.0, 0.0), square[3]];
        let bent = [square[0], square[1], Vec3::new(1.0, 1.0, 0.1), square[3]];
        let other_light = LightTriangle {
            emission: Vec3::splat(2.0),
            ..b
        };
        let flipped = LightTriangle {
            vertices: [b.vertices[0], b.vertices[2], b.vertices[1]],
            normal: -b.normal,
            ..b
        };
        for (case, triangles, patches) in [
            ("square", vec![a, b], 1),
            ("trapezoid", split_quad(trapezoid, Vec3::ONE).to_vec(), 2),
            ("bent quad", split_quad(bent, Vec3::ONE).to_vec(), 2),
            ("two emissions", vec![a, other_light], 2),
            ("opposite windings", vec![a, flipped], 2),
            ("a third triangle on the shared edge", vec![a, b, b], 2),
        ] {
            let lights = Lights::new(triangles.clone());
            assert_eq!(lights.len(), patches, "{case}");
            let area: f32 = triangles.iter().map(|t| triangle_area(t.vertices)).sum();
            assert!((lights.total_area() - area).abs() < 1e-6, "{case}");
        }
    }

    /// Far from the origin the fourth corner is only a parallelogram's up to rounding: the
    /// rectangle is still merged, and the difference is in the sampled points' error bound.
    #[test]
    fn a_rectangle_far_from_the_origin_merges_with_its_rounding_in_the_error_bound() {
        let offset = Vec3::new(1.0e5, -3.0e4, 7.0e3);
        let corners = [
            Vec3::new(-0.23, -0.18, 0.99),
            Vec3::new(0.23, -0.18, 0.99),
            Vec3::new(0.23, 0.2, 0.99),
            Vec3::new(-0.23, 0.2, 0.99),
        ]
        .map(|c| c * 1.1 + offset);
        let lights = Lights::new(split_quad(corners, Vec3::ONE).to_vec());
        assert_eq!(lights.len(), 1);
        let patch = lights.patches()[0];
        assert!(patch.parallelogram);
        let far = lights.sample(0.0, Vec2::ONE);
        let corner = corners[3];
        assert!(
            (far.position - corner).abs().cmple(far.point.error).all(),
            "the fourth corner {corner} lies within the error bound {} of {}",
            far.point.error,
            far.position
        );
    }
}
