//! OBJ/MTL files, through tobj, into validated triangles and Lambertian materials.

use super::mtl;
use anyhow::{Context, Result, anyhow, bail};
use glam::{Vec2, Vec3};
use std::cell::RefCell;
use std::io::Cursor;
use std::path::{Path, PathBuf};
use wavepath_stages::material::bsdf::{Bsdf, MIN_ALPHA};
use wavepath_stages::material::texture::Texture;
use wavepath_stages::world::{InputTriangle, Material};

/// Reflectance of the material given to faces without one (and to every face when the MTL
/// is missing): a mid grey.
pub const DEFAULT_REFLECTANCE: f32 = 0.5;

/// The triangles, materials and textures of one OBJ file.
#[derive(Debug, Default)]
pub struct ObjMesh {
    /// The images the materials' `map_Kd` name, in first-use order.
    pub textures: Vec<Texture>,
    /// Non-degenerate, finite triangles; material indices are offset as asked.
    pub triangles: Vec<InputTriangle>,
    /// The file's materials, in MTL order, then the default grey.
    pub materials: Vec<Material>,
    /// Zero-area triangles that were skipped.
    pub degenerate: usize,
    /// Problems that do not stop the render (a missing MTL, say).
    pub warnings: Vec<String>,
    /// Every file the mesh was read from besides the OBJ itself (its MTL, its textures), in
    /// reading order: with the OBJ before them, what the scene's hash covers.
    pub sources: Vec<PathBuf>,
}

/// Loads `path`, numbering its materials from `material_offset` and its textures from
/// `texture_offset`.
pub fn load(path: &Path, material_offset: u32, texture_offset: u32) -> Result<ObjMesh> {
    let text =
        std::fs::read(path).with_context(|| format!("cannot read OBJ file {}", path.display()))?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mtl_problem: RefCell<Option<String>> = RefCell::new(None);
    let mtl_missing: RefCell<Option<PathBuf>> = RefCell::new(None);
    let mtl_read: RefCell<Option<PathBuf>> = RefCell::new(None);
    let mtl_warnings: RefCell<Vec<String>> = RefCell::new(Vec::new());
    // Borrowed where the file is UTF-8 (tobj reads the same bytes): no copy of a big mesh.
    let text_for_errors = String::from_utf8_lossy(&text);
    let statements = super::statements::scan_obj(path, &text_for_errors);
    let options = tobj::LoadOptions {
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };

    let (models, materials) =
        tobj::load_obj_buf(&mut Cursor::new(&text[..]), &options, |mtl_name| {
            let mtl_path = dir.join(mtl_name);
            let Ok(mtl_text) = std::fs::read_to_string(&mtl_path) else {
                *mtl_missing.borrow_mut() = Some(mtl_path);
                return Err(tobj::LoadError::OpenFileFailed);
            };
            *mtl_read.borrow_mut() = Some(mtl_path.clone());
            mtl_warnings
                .borrow_mut()
                .extend(super::statements::scan_mtl(&mtl_path, &mtl_text));
            if let Some(problem) = mtl::first_problem(&mtl_text) {
                *mtl_problem.borrow_mut() = Some(format!("{}: {problem}", mtl_path.display()));
                return Err(tobj::LoadError::MaterialParseError);
            }
            tobj::load_mtl_buf(&mut Cursor::new(mtl_text)).inspect_err(|e| {
                *mtl_problem.borrow_mut() = Some(format!("{}: {e}", mtl_path.display()));
            })
        })
        .map_err(
            |e| match super::statements::obj_error_line(&text_for_errors, &e) {
                Some(line) => anyhow!("{}:{line}: OBJ parse error: {e}", path.display()),
                None => anyhow!("{}: OBJ parse error: {e}", path.display()),
            },
        )?;

    if let Some(problem) = mtl_problem.into_inner() {
        bail!("malformed MTL file {problem}");
    }
    let mut mesh = ObjMesh::default();
    mesh.warnings.extend(statements.warnings);
    mesh.warnings.extend(mtl_warnings.into_inner());
    let library = mtl_read.into_inner();
    let loaded = match materials {
        Ok(m) => m,
        Err(_) => {
            if let Some(missing) = mtl_missing.into_inner() {
                mesh.warnings.push(format!(
                    "{}: material library {} not found; using a grey Lambertian (ρ = {DEFAULT_REFLECTANCE}) for every face",
                    path.display(),
                    missing.display()
                ));
            }
            Vec::new()
        }
    };
    // A `usemtl` the library lacks would silently shade grey: refused, where a library was
    // read (without one, every face is grey and a warning says so).
    if let Some(library) = &library {
        for (line, name) in &statements.usemtl {
            if !loaded.iter().any(|m| &m.name == name) {
                let defined: Vec<&str> = loaded.iter().map(|m| m.name.as_str()).collect();
                bail!(
                    "{}:{line}: `usemtl {name}`: {} defines no such material (it defines: {})",
                    path.display(),
                    library.display(),
                    if defined.is_empty() {
                        "none".to_string()
                    } else {
                        defined.join(", ")
                    }
                );
            }
        }
    }
    mesh.sources.extend(library);
    mesh.materials = loaded.iter().map(material_from_mtl).collect();
    for (material, source) in mesh.materials.iter_mut().zip(&loaded) {
        let Some(name) = &source.diffuse_texture else {
            continue;
        };
        if !matches!(
            material.bsdf,
            Bsdf::Lambertian { .. } | Bsdf::Plastic { .. }
        ) {
            continue;
        }
        let texture_path = dir.join(name);
        match load_texture(&texture_path) {
            Ok(texture) => {
                mesh.sources.push(texture_path);
                material.texture = Some(texture_offset + mesh.textures.len() as u32);
                mesh.textures.push(texture);
            }
            Err(e) => mesh.warnings.push(format!(
                "{}: {e:#}; material '{}' is untextured",
                path.display(),
                source.name
            )),
        }
    }
    let default_material = material_offset + mesh.materials.len() as u32;
    mesh.materials.push(Material::diffuse(
        Vec3::splat(DEFAULT_REFLECTANCE),
        Vec3::ZERO,
    ));

    for model in &models {
        let m = &model.mesh;
        let positions = vec3s(&m.positions)
            .with_context(|| format!("{}: object '{}'", path.display(), model.name))?;
        let normals = vec3s(&m.normals)
            .with_context(|| format!("{}: object '{}'", path.display(), model.name))?;
        let has_normals = !m.normal_indices.is_empty() && m.normal_indices.len() == m.indices.len();
        let uvs: Vec<Vec2> = m.texcoords.chunks_exact(2).map(Vec2::from_slice).collect();
        let has_uvs = !m.texcoord_indices.is_empty() && m.texcoord_indices.len() == m.indices.len();
        let material = match m.material_id {
            Some(id) if id < loaded.len() => material_offset + id as u32,
            _ => default_material,
        };
        for (f, corner) in m.indices.chunks_exact(3).enumerate() {
            let corner_positions = lookup(&positions, corner).ok_or_else(|| {
                anyhow!(
                    "{}: object '{}': face index out of range",
                    path.display(),
                    model.name
                )
            })?;
            if triangle_area_twice(corner_positions) == 0.0 {
                mesh.degenerate += 1;
                continue;
            }
            let corner_normals = if has_normals {
                let n = lookup(&normals, &m.normal_indices[3 * f..3 * f + 3]).ok_or_else(|| {
                    anyhow!(
                        "{}: object '{}': normal index out of range",
                        path.display(),
                        model.name
                    )
                })?;
                // A zero normal cannot shade: fall back to the face's own.
                (n.iter().all(|v| v.length_squared() > 0.0)).then(|| n.map(Vec3::normalize))
            } else {
                None
            };
            let corner_uvs = if has_uvs {
                let t = &m.texcoord_indices[3 * f..3 * f + 3];
                let get = |k: usize| uvs.get(t[k] as usize).copied().filter(|uv| uv.is_finite());
                match (get(0), get(1), get(2)) {
                    (Some(a), Some(b), Some(c)) => Some([a, b, c]),
                    _ => bail!(
                        "{}: object '{}': texture coordinate index out of range or not finite",
                        path.display(),
                        model.name
                    ),
                }
            } else {
                None
            };
            mesh.triangles.push(InputTriangle {
                positions: corner_positions,
                normals: corner_normals,
                uvs: corner_uvs,
                material,
            });
        }
    }
    Ok(mesh)
}

/// Index of refraction of a dielectric whose MTL gives no `Ni`.
pub const DEFAULT_IOR: f32 = 1.5;

/// The BSDF and emission an MTL material stands for (docs/scene-format.md, "OBJ and MTL", has the table):
///
/// - `illum 3` or `5`: a perfect mirror of reflectance `Ks` (white when `Ks` is absent);
/// - `illum 4`, `6` or `7`: a smooth dielectric of index `Ni` (1.5 when absent), transmission
///   tint `Tf` (white when absent);
/// - otherwise, `Ks` > 0 with a roughness, α = `Pr`² (the usual remapping of perceptual
///   roughness) or α = √(2 / (`Ns` + 2)) from a Phong exponent (Walter et al. 2007): with no
///   (or a black) `Kd`, a GGX conductor of normal-incidence reflectance `Ks` (a mirror for α
///   below [`MIN_ALPHA`]); with a `Kd`, rough plastic (diffuse `Kd` under a GGX coat of `Ks`);
/// - otherwise: Lambertian of reflectance `Kd` (a `Ks` without `Ns` or `Pr` is ignored).
///
/// `Ke` > 0 makes any of them an emitter as well.
pub fn material_from_mtl(m: &tobj::Material) -> Material {
    let kd = m.diffuse.map(Vec3::from);
    let ks = m.specular.map(Vec3::from).unwrap_or(Vec3::ZERO);
    let emission = Vec3::from(m.emissive.unwrap_or([0.0; 3]));
    let param = |name: &str| -> Option<Vec<f32>> {
        m.unknown_param.get(name).map(|v| {
            v.split_whitespace()
                .filter_map(|w| w.parse().ok())
                .collect()
        })
    };
    let roughness = param("Pr").and_then(|v| v.first().copied());
    let tint = param("Tf")
        .filter(|v| v.len() >= 3)
        .map_or(Vec3::ONE, |v| Vec3::new(v[0], v[1], v[2]));
    let bsdf = match m.illumination_model {
        Some(3 | 5) => Bsdf::Mirror {
            reflectance: if ks.max_element() > 0.0 {
                ks
            } else {
                Vec3::ONE
            },
        },
        Some(4 | 6 | 7) => Bsdf::Dielectric {
            ior: m.optical_density.unwrap_or(DEFAULT_IOR),
            transmission: tint,
        },
        _ => {
            let diffuse = kd.filter(|kd| kd.max_element() > 0.0);
            let alpha = roughness
                .map(|r| r * r)
                .or_else(|| m.shininess.map(|ns| (2.0 / (ns.max(0.0) + 2.0)).sqrt()));
            match (ks.max_element() > 0.0, alpha, diffuse) {
                (true, Some(alpha), None) if alpha < MIN_ALPHA => Bsdf::Mirror { reflectance: ks },
                (true, Some(alpha), None) => Bsdf::Conductor {
                    reflectance: ks,
                    alpha,
                },
                (true, Some(alpha), Some(diffuse)) => Bsdf::Plastic {
                    diffuse,
                    specular: ks,
                    alpha: alpha.max(MIN_ALPHA),
                },
                _ => Bsdf::Lambertian {
                    reflectance: kd.unwrap_or(Vec3::splat(DEFAULT_REFLECTANCE)),
                },
            }
        }
    };
    Material {
        bsdf,
        emission,
        texture: None,
    }
}

/// An 8-bit sRGB image file (PNG or JPEG) as a linear-RGB texture.
pub fn load_texture(path: &Path) -> Result<Texture> {
    let image = image::open(path)
        .with_context(|| format!("cannot read texture {}", path.display()))?
        .to_rgb8();
    let decode: Vec<f32> = (0..=255u8)
        .map(|c| decode_srgb(f32::from(c) / 255.0))
        .collect();
    let texels = image
        .pixels()
        .map(|p| {
            Vec3::new(
                decode[p[0] as usize],
                decode[p[1] as usize],
                decode[p[2] as usize],
            )
        })
        .collect();
    Texture::new(image.width() as usize, image.height() as usize, texels)
        .map_err(|e| anyhow!("{}: {e}", path.display()))
}

/// An sRGB-encoded value in [0, 1] as linear (IEC 61966-2-1).
pub fn decode_srgb(encoded: f32) -> f32 {
    if encoded <= 0.040_45 {
        encoded / 12.92
    } else {
        ((encoded + 0.055) / 1.055).powf(2.4)
    }
}

/// Groups a flat coordinate list into vectors, refusing NaN and infinity.
fn vec3s(flat: &[f32]) -> Result<Vec<Vec3>> {
    if let Some(i) = flat.iter().position(|v| !v.is_finite()) {
        bail!(
            "vertex data has a NaN or infinite value (coordinate {})",
            i / 3 + 1
        );
    }
    Ok(flat.chunks_exact(3).map(Vec3::from_slice).collect())
}

/// The three vectors a face's indices name, or `None` if one is out of range.
fn lookup(values: &[Vec3], indices: &[u32]) -> Option<[Vec3; 3]> {
    Some([
        *values.get(indices[0] as usize)?,
        *values.get(indices[1] as usize)?,
        *values.get(indices[2] as usize)?,
    ])
}

/// Twice the area, computed so that degenerate means exactly zero or not finite.
fn triangle_area_twice(v: [Vec3; 3]) -> f32 {
    let a = (v[1] - v[0]).cross(v[2] - v[0]).length();
    if a.is_finite() { a } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mtl(f: impl FnOnce(&mut tobj::Material)) -> Bsdf {
        let mut m = tobj::Material::default();
        f(&mut m);
        material_from_mtl(&m).bsdf
    }

    #[test]
    fn mtl_statements_map_to_the_documented_bsdfs() {
        let grey = [0.5, 0.5, 0.5];
        assert_eq!(
            mtl(|m| m.diffuse = Some(grey)),
            Bsdf::Lambertian {
                reflectance: Vec3::splat(0.5)
            }
        );
        assert!(
            matches!(mtl(|m| m.illumination_model = Some(3)), Bsdf::Mirror { reflectance } if reflectance == Vec3::ONE)
        );
        let glass = mtl(|m| {
            m.illumination_model = Some(7);
            m.optical_density = Some(1.33);
        });
        assert_eq!(
            glass,
            Bsdf::Dielectric {
                ior: 1.33,
                transmission: Vec3::ONE
            }
        );
        let pr = mtl(|m| {
            m.specular = Some(grey);
            m.unknown_param.insert("Pr".into(), "0.5".into());
        });
        assert_eq!(
            pr,
            Bsdf::Conductor {
                reflectance: Vec3::splat(0.5),
                alpha: 0.25
            }
        );
        let ns = mtl(|m| {
            m.specular = Some(grey);
            m.shininess = Some(98.0);
        });
        assert!(
            matches!(ns, Bsdf::Conductor { alpha, .. } if (alpha - (2.0f32 / 100.0).sqrt()).abs() < 1e-6)
        );
        let plastic = mtl(|m| {
            m.diffuse = Some(grey);
            m.specular = Some([0.04; 3]);
            m.shininess = Some(48.0);
        });
        assert!(matches!(plastic, Bsdf::Plastic { .. }));
        // A Ks without any roughness statement stays Lambertian.
        let plain = mtl(|m| {
            m.diffuse = Some(grey);
            m.specular = Some(grey);
        });
        assert!(matches!(plain, Bsdf::Lambertian { .. }));
    }
}
