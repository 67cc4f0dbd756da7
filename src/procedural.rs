//! Procedural meshes, generated reproducibly rather than shipped as opaque files: geodesic
//! spheres for the test scenes and the glass sphere of `scenes/cornell-box-glossy/`, and the
//! million-triangle displaced sphere of `scenes/bigmesh/` for the ray benchmarks.

use glam::Vec3;
use std::collections::HashMap;
use std::io::{self, Write};
use wavepath_stages::world::InputTriangle;

/// A geodesic unit sphere: the icosahedron with each face split into 4 `levels` times and
/// the new vertices pushed onto the sphere; 20 · 4^levels triangles, counter-clockwise seen
/// from outside (normals point out). A midpoint is computed from its edge's two endpoints in
/// the same order for both faces that share the edge, so the mesh is closed bit for bit.
pub fn icosphere(levels: u32) -> Vec<[Vec3; 3]> {
    let t = (1.0 + 5.0f32.sqrt()) / 2.0;
    let corners = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ];
    let v: Vec<Vec3> = corners
        .iter()
        .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
        .collect();
    let faces: [[usize; 3]; 20] = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let mut tris: Vec<[Vec3; 3]> = faces.iter().map(|f| [v[f[0]], v[f[1]], v[f[2]]]).collect();
    // The same midpoint whichever way round its edge is walked.
    let midpoint = |a: Vec3, b: Vec3| {
        let (p, q) = if a.to_array() < b.to_array() {
            (a, b)
        } else {
            (b, a)
        };
        (p + q).normalize()
    };
    for _ in 0..levels {
        tris = tris
            .iter()
            .flat_map(|&[a, b, c]| {
                let (ab, bc, ca) = (midpoint(a, b), midpoint(b, c), midpoint(c, a));
                [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
            })
            .collect();
    }
    tris
}

/// A closed UV sphere of `nu` segments around and `nv` rings from pole to pole, its radius
/// displaced by a few sinusoids (so the BVH cannot exploit a perfect sphere), counter-clockwise
/// seen from outside: 2·nu·(nv − 1) triangles. With the defaults of `wavepath gen
/// displaced-sphere` (1024 × 512, centre (0.25, 0.45, 0.25), radius 0.3) it is the ~1M-triangle
/// mesh that `../shared/peers/embree_rays.py --bigmesh` writes, triangle for triangle.
pub fn displaced_sphere(nu: u32, nv: u32, centre: Vec3, radius: f32) -> Vec<[Vec3; 3]> {
    use std::f64::consts::PI;
    let (nu, nv) = (nu.max(3) as usize, nv.max(3) as usize);
    let (c, r0) = (centre.as_dvec3(), f64::from(radius));
    let mut vertices: Vec<Vec3> = Vec::with_capacity((nv - 1) * nu + 2);
    for i in 1..nv {
        let t = PI * i as f64 / nv as f64;
        for j in 0..nu {
            let p = 2.0 * PI * j as f64 / nu as f64;
            let displacement = 0.05 * (10.0 * t).sin() * (14.0 * p).cos()
                + 0.02 * (37.0 * t + 1.3).sin() * (29.0 * p).sin()
                + 0.01 * (97.0 * t).sin() * (83.0 * p + 0.7).cos();
            let r = r0 * (1.0 + displacement);
            let offset = glam::DVec3::new(t.sin() * p.cos(), t.cos(), t.sin() * p.sin()) * r;
            vertices.push((offset + c).as_vec3());
        }
    }
    let (top, bottom) = (vertices.len(), vertices.len() + 1);
    vertices.push((c + glam::DVec3::new(0.0, r0, 0.0)).as_vec3());
    vertices.push((c - glam::DVec3::new(0.0, r0, 0.0)).as_vec3());
    let at = |i: usize, j: usize| i * nu + j % nu;
    let mut faces: Vec<[usize; 3]> = Vec::with_capacity(2 * nu * (nv - 1));
    for j in 0..nu {
        faces.push([top, at(0, j + 1), at(0, j)]);
        faces.push([bottom, at(nv - 2, j), at(nv - 2, j + 1)]);
    }
    let quads: Vec<(usize, usize)> = (0..nv - 2)
        .flat_map(|i| (0..nu).map(move |j| (i, j)))
        .collect();
    // All first halves of the quads, then all second halves: the peer script's order.
    faces.extend(
        quads
            .iter()
            .map(|&(i, j)| [at(i, j), at(i, j + 1), at(i + 1, j + 1)]),
    );
    faces.extend(
        quads
            .iter()
            .map(|&(i, j)| [at(i, j), at(i + 1, j + 1), at(i + 1, j)]),
    );
    faces.into_iter().map(|f| f.map(|v| vertices[v])).collect()
}

/// How [`write_obj`] labels the mesh.
#[derive(Clone, Debug, Default)]
pub struct ObjOptions {
    /// A `mtllib` line to write.
    pub mtllib: Option<String>,
    /// A `usemtl` line to write before the faces.
    pub material: Option<String>,
    /// Write per-vertex normals (the unit position, for a sphere centred at `centre`).
    pub smooth_about: Option<Vec3>,
}

/// Writes `triangles` as an OBJ with shared vertices (identical positions, bit for bit,
/// become one vertex).
pub fn write_obj(
    triangles: &[[Vec3; 3]],
    options: &ObjOptions,
    out: &mut impl Write,
) -> io::Result<()> {
    writeln!(
        out,
        "# {} triangles, written by `wavepath gen`",
        triangles.len()
    )?;
    if let Some(lib) = &options.mtllib {
        writeln!(out, "mtllib {lib}")?;
    }
    let mut index: HashMap<[u32; 3], usize> = HashMap::new();
    let mut vertices: Vec<Vec3> = Vec::new();
    let faces: Vec<[usize; 3]> = triangles
        .iter()
        .map(|t| {
            t.map(|p| {
                *index
                    .entry(p.to_array().map(f32::to_bits))
                    .or_insert_with(|| {
                        vertices.push(p);
                        vertices.len()
                    })
            })
        })
        .collect();
    for p in &vertices {
        writeln!(out, "v {} {} {}", p.x, p.y, p.z)?;
    }
    if let Some(centre) = options.smooth_about {
        for p in &vertices {
            let n = (*p - centre).normalize_or_zero();
            writeln!(out, "vn {} {} {}", n.x, n.y, n.z)?;
        }
    }
    if let Some(m) = &options.material {
        writeln!(out, "usemtl {m}")?;
    }
    for [a, b, c] in faces {
        if options.smooth_about.is_some() {
            writeln!(out, "f {a}//{a} {b}//{b} {c}//{c}")?;
        } else {
            writeln!(out, "f {a} {b} {c}")?;
        }
    }
    Ok(())
}

/// `triangles` as scene input of one `material`, flat-shaded and without texture
/// coordinates: how the benchmarks put a generated mesh into a loaded scene.
pub fn flat_input_triangles(
    triangles: Vec<[Vec3; 3]>,
    material: u32,
) -> impl Iterator<Item = InputTriangle> {
    triangles.into_iter().map(move |positions| InputTriangle {
        positions,
        normals: None,
        uvs: None,
        material,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icosphere_is_closed_with_outward_normals() {
        let tris = icosphere(2);
        assert_eq!(tris.len(), 320);
        assert_closed_with_normals_out_of(&tris, Vec3::ZERO);
    }

    #[test]
    fn displaced_sphere_is_closed_with_outward_normals() {
        let centre = Vec3::new(0.25, 0.45, 0.25);
        let tris = displaced_sphere(64, 32, centre, 0.3);
        assert_eq!(tris.len(), 2 * 64 * 31);
        assert_closed_with_normals_out_of(&tris, centre);
    }

    fn assert_closed_with_normals_out_of(tris: &[[Vec3; 3]], centre: Vec3) {
        // Closed: every edge is shared by exactly two faces, walked in opposite directions.
        let mut edges: HashMap<([u32; 3], [u32; 3]), i32> = HashMap::new();
        for t in tris {
            for k in 0..3 {
                let (a, b) = (
                    t[k].to_array().map(f32::to_bits),
                    t[(k + 1) % 3].to_array().map(f32::to_bits),
                );
                *edges.entry((a, b)).or_default() += 1;
                assert!(
                    *edges.get(&(a, b)).unwrap_or(&0) == 1,
                    "an edge walked twice the same way"
                );
            }
            let n = (t[1] - t[0]).cross(t[2] - t[0]);
            assert!(
                n.dot(t[0] + t[1] + t[2] - 3.0 * centre) > 0.0,
                "normal points out"
            );
        }
        for (a, b) in edges.keys() {
            assert!(edges.contains_key(&(*b, *a)), "an edge with one face only");
        }
    }

    #[test]
    fn obj_round_trip_shares_vertices() {
        let tris = icosphere(1);
        let mut text = Vec::new();
        write_obj(
            &tris,
            &ObjOptions {
                material: Some("glass".into()),
                ..Default::default()
            },
            &mut text,
        )
        .expect("writes");
        let text = String::from_utf8(text).expect("utf-8");
        assert_eq!(
            text.lines().filter(|l| l.starts_with("v ")).count(),
            42,
            "an icosphere of level 1 has 42 vertices"
        );
        assert_eq!(text.lines().filter(|l| l.starts_with("f ")).count(), 80);
    }
}
