//! Procedural meshes, generated reproducibly rather than shipped as opaque files: geodesic
//! spheres for the test scenes and the glass sphere of `scenes/cornell-box-glossy/`.

use glam::Vec3;
use std::collections::HashMap;
use std::io::{self, Write};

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icosphere_is_closed_with_outward_normals() {
        let tris = icosphere(2);
        assert_eq!(tris.len(), 320);
        // Closed: every edge is shared by exactly two faces, walked in opposite directions.
        let mut edges: HashMap<([u32; 3], [u32; 3]), i32> = HashMap::new();
        for t in &tris {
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
            assert!(n.dot(t[0] + t[1] + t[2]) > 0.0, "normal points out");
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
