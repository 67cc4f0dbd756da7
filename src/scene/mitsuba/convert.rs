//! A Mitsuba scene's objects ([`super::objects`]) as a wavepath [`Scene`], for the plugins
//! wavepath renders with Mitsuba's meaning: the `perspective` sensor (`fov` along
//! `fov_axis`, `to_world`) with an `hdrfilm` (size) and a `box` filter, the sampler's
//! `sample_count` as the spp; `obj`, `rectangle` and `cube` shapes (`to_world`,
//! `face_normals`, `flip_normals`); `diffuse` and `twosided` BSDFs with colours or spectra;
//! `area` emitters. Anything else that would change the image is refused, naming it and
//! where it is; properties that do not change the image are accepted.

use super::document::{Defines, read};
use super::objects::{Object, Value, objects};
use super::spectrum::Role;
use super::transform::transform_point;
use crate::scene::hash::{Hashing, Sources};
use crate::scene::{Scene, View, default_name};
use anyhow::{Context, Result, anyhow, bail};
use glam::{DVec3, Vec3};
use std::path::Path;
use std::rc::Rc;
use wavepath_stages::film::pixel_filter::PixelFilter;
use wavepath_stages::material::bsdf::Bsdf;
use wavepath_stages::world::{InputTriangle, Material, SceneInput};

/// A triangle's three corners (or their normals).
type Corners = [DVec3; 3];

/// Segments around a tessellated `disk`: its area falls short of π by (2π/n)²/6
/// relative, 2.5e-5 (`tests::disks_and_spheres_are_tessellated_finely_enough`).
const DISK_SEGMENTS: usize = 512;

/// Rings of a tessellated `disk`, from the centre out.
const DISK_RINGS: usize = 16;

/// Subdivisions of the icosahedron for a `sphere` (20·4⁶ = 81,920 triangles): its area
/// falls short of 4πr² by 4e-5 relative and its silhouette by 2e-5 r.
const SPHERE_LEVELS: u32 = 6;

/// Mitsuba's named indices of refraction (`ior.h`: measured at about 589 nm, 0–20 °C).
const NAMED_IOR: [(&str, f64); 23] = [
    ("vacuum", 1.0),
    ("helium", 1.000036),
    ("hydrogen", 1.000132),
    ("air", 1.000277),
    ("carbon dioxide", 1.00045),
    ("water", 1.3330),
    ("acetone", 1.36),
    ("ethanol", 1.361),
    ("carbon tetrachloride", 1.461),
    ("glycerol", 1.4729),
    ("benzene", 1.501),
    ("silicone oil", 1.52045),
    ("bromine", 1.661),
    ("water ice", 1.31),
    ("fused quartz", 1.458),
    ("pyrex", 1.470),
    ("acrylic glass", 1.49),
    ("polypropylene", 1.49),
    ("bk7", 1.5046),
    ("sodium chloride", 1.544),
    ("amber", 1.55),
    ("pet", 1.5750),
    ("diamond", 2.419),
];

/// Properties that a Mitsuba version accepted and that do not change the image.
const HARMLESS: [&str; 9] = [
    "high_quality_edges",
    "banner",
    "file_format",
    "pixel_format",
    "component_format",
    "rr_depth",
    "seed",
    "focus_distance",
    "far_clip",
];

/// Loads the Mitsuba scene at `path` with `defines` for its parameters.
pub fn load(path: &Path, hashing: Hashing, defines: &Defines) -> Result<Scene> {
    let (root, files) = read(path, defines)?;
    let mut sources = Sources::new(hashing);
    files.into_iter().for_each(|file| sources.push(file));
    let scene = objects(&root)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let mut warnings = Vec::new();
    let mut input = SceneInput::default();
    let mut visited: Vec<Rc<Object>> = Vec::new();
    let mut one_sided = 0;
    for shape in scene.children_of("shape") {
        one_sided += usize::from(add_shape(
            &shape,
            dir,
            &mut input,
            &mut sources,
            &mut visited,
        )?);
        visited.push(shape);
    }
    if one_sided > 0 {
        warnings.push(format!(
            "{}: {one_sided} shape(s) have a one-sided BSDF, black from behind in Mitsuba; \
             wavepath renders them two-sided, which differs only where a back face is seen",
            scene.at
        ));
    }
    // Objects declared at the top for references are read where they are referred to.
    for class in ["bsdf", "texture"] {
        scene.children_of(class);
    }
    let sensors = scene.children_of("sensor");
    let sensor = match sensors.as_slice() {
        [sensor] => sensor,
        [] => bail!("{}: the scene has no <sensor>", scene.at),
        [_, second, ..] => bail!("{}: a second <sensor>: wavepath renders one", second.at),
    };
    let camera = camera(sensor, &mut visited)?;
    let mut max_depth = None;
    for integrator in scene.children_of("integrator") {
        match integrator.plugin.as_str() {
            "path" => {
                if integrator.boolean("hide_emitters", false)? {
                    bail!("{}: `hide_emitters` is not supported yet", integrator.at);
                }
                // Mitsuba counts segments (1: emitters seen directly; 2: direct light);
                // wavepath counts surface vertices, and its last one still takes its
                // direct light: D segments are D − 1 vertices.
                max_depth = match integrator.integer("max_depth", -1)? {
                    -1 => None,
                    depth @ 2.. => Some(u32::try_from(depth - 1).unwrap_or(u32::MAX)),
                    depth => bail!(
                        "{}: `max_depth` {depth}: at least 2 (direct light), or -1 \
                         (unbounded) are supported",
                        integrator.at
                    ),
                };
            }
            other => warnings.push(format!(
                "{}: integrator `{other}` rendered as `path` with unbounded depth",
                integrator.at
            )),
        }
        visited.push(integrator);
    }
    visited.push(sensor.clone());
    refuse_unread(&scene, &visited)?;
    if input.triangles.is_empty() {
        bail!("{}: the scene has no shapes to render", scene.at);
    }
    Ok(Scene {
        input,
        view: camera.view,
        width: camera.width,
        height: camera.height,
        spp: camera.spp,
        max_depth,
        pixel_filter: camera.pixel_filter,
        seed: 0,
        name: default_name(path),
        warnings,
        sources,
    })
}

/// What the sensor says.
struct SensorSettings {
    view: View,
    width: u32,
    height: u32,
    spp: u32,
    pixel_filter: PixelFilter,
}

/// The `perspective` sensor with its film, filter and sampler.
fn camera(sensor: &Rc<Object>, visited: &mut Vec<Rc<Object>>) -> Result<SensorSettings> {
    if sensor.plugin != "perspective" {
        bail!(
            "{}: sensor `{}` is not supported (supported: perspective)",
            sensor.at,
            sensor.plugin
        );
    }
    // Mitsuba's default filter is a Gaussian of σ = 0.5.
    let mut pixel_filter = PixelFilter::gaussian(0.5);
    let films = sensor.nested("film");
    let (width, height) = match films.first() {
        Some(film) => {
            if film.plugin != "hdrfilm" {
                bail!(
                    "{}: film `{}` is not supported (supported: hdrfilm)",
                    film.at,
                    film.plugin
                );
            }
            for filter in film.nested("rfilter") {
                pixel_filter = match filter.plugin.as_str() {
                    "box" => PixelFilter::Box,
                    "tent" => PixelFilter::Tent {
                        radius: positive(&filter, "radius", 1.0)? as f32,
                    },
                    "gaussian" => PixelFilter::gaussian(positive(&filter, "stddev", 0.5)? as f32),
                    other => bail!(
                        "{}: pixel filter `{other}` is not supported (supported: box, tent, gaussian)",
                        filter.at
                    ),
                };
                visited.push(filter);
            }
            let size = |name, default| -> Result<u32> {
                u32::try_from(film.integer(name, default)?)
                    .ok()
                    .filter(|&n| n > 0)
                    .ok_or_else(|| anyhow!("{}: `{name}` must be a positive integer", film.at))
            };
            (size("width", 768)?, size("height", 576)?)
        }
        None => (768, 576),
    };
    films.into_iter().for_each(|film| visited.push(film));
    let mut spp = 4;
    for sampler in sensor.nested("sampler") {
        spp = u32::try_from(sampler.integer("sample_count", 4)?)
            .ok()
            .filter(|&n| n > 0)
            .ok_or_else(|| anyhow!("{}: `sample_count` must be positive", sampler.at))?;
        visited.push(sampler);
    }
    let Some(fov) = sensor.property("fov") else {
        bail!(
            "{}: the perspective sensor needs `fov` (focal_length is not supported yet)",
            sensor.at
        );
    };
    let fov = match fov.value {
        Value::Float(v) => v,
        Value::Integer(v) => v as f64,
        _ => bail!("{}: `fov` is not a number", fov.at),
    };
    let axis = sensor.string("fov_axis")?.unwrap_or("x").to_string();
    let (w, h) = (f64::from(width), f64::from(height));
    let half = (0.5 * fov.to_radians()).tan();
    // tan(vfov / 2) from tan(fov / 2) along the named axis.
    let vertical_half = match axis.as_str() {
        "x" => half * h / w,
        "y" => half,
        "diagonal" => half * h / (w * w + h * h).sqrt(),
        "smaller" if w < h => half * h / w,
        "smaller" => half,
        "larger" if w > h => half * h / w,
        "larger" => half,
        other => bail!(
            "{}: fov_axis `{other}`: expected x, y, diagonal, smaller or larger",
            sensor.at
        ),
    };
    let near = sensor.float("near_clip", 1e-2)?;
    if near < 0.0 {
        bail!("{}: near_clip must not be negative", sensor.at);
    }
    let to_world = sensor.transform("to_world")?;
    let origin = transform_point(&to_world, DVec3::ZERO);
    let forward = to_world.transform_vector3(DVec3::Z);
    let up = to_world.transform_vector3(DVec3::Y);
    // Mitsuba's local +x is the camera's left; a transform that mirrors it would mirror
    // the image, which the look-at camera cannot.
    if to_world.transform_vector3(DVec3::X).dot(up.cross(forward)) <= 0.0 {
        bail!(
            "{}: a sensor `to_world` that mirrors the image is not supported",
            sensor.at
        );
    }
    Ok(SensorSettings {
        view: View {
            origin: origin.as_vec3(),
            target: (origin + forward).as_vec3(),
            up: up.as_vec3(),
            vfov: (2.0 * vertical_half.atan()).to_degrees() as f32,
        },
        width,
        height,
        spp,
        pixel_filter,
    })
}

/// The positive number property `name` of `object`, or `default`.
fn positive(object: &Object, name: &str, default: f64) -> Result<f64> {
    let value = object.float(name, default)?;
    if !(value > 0.0 && value.is_finite()) {
        bail!(
            "{}: `{name}` of {} must be positive",
            object.at,
            object.describe()
        );
    }
    Ok(value)
}

/// Adds the triangles and material of `shape`; returns whether its BSDF is one-sided.
fn add_shape(
    shape: &Rc<Object>,
    dir: &Path,
    input: &mut SceneInput,
    sources: &mut Sources,
    visited: &mut Vec<Rc<Object>>,
) -> Result<bool> {
    let (material, one_sided) = material(shape, visited)?;
    let index = input.materials.len() as u32;
    input.materials.push(material);
    let to_world = shape.transform("to_world")?;
    let flip = shape.boolean("flip_normals", false)?;
    let mut triangles: Vec<Corners> = Vec::new();
    let mut normals: Option<Vec<Corners>> = None;
    match shape.plugin.as_str() {
        "obj" => {
            let file = shape
                .string("filename")?
                .ok_or_else(|| anyhow!("{}: an obj shape needs `filename`", shape.at))?;
            let path = dir.join(file);
            sources.push(path.clone());
            let (mesh_triangles, mesh_normals) =
                obj_triangles(&path).with_context(|| format!("{}: shape `obj`", shape.at))?;
            triangles = mesh_triangles;
            if !shape.boolean("face_normals", false)? {
                normals = mesh_normals;
            }
        }
        "rectangle" => {
            let c = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]
                .map(|[x, y]| DVec3::new(x, y, 0.0));
            triangles = vec![[c[0], c[1], c[2]], [c[0], c[2], c[3]]];
        }
        "cube" => {
            for axis in 0..3 {
                for side in [-1.0, 1.0] {
                    // The face at coordinate `side` on `axis`, wound to face outwards.
                    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                    let corner = |a: f64, b: f64| {
                        let mut p = DVec3::ZERO;
                        p[axis] = side;
                        p[u] = a;
                        p[v] = b * side;
                        p
                    };
                    let q = [
                        corner(-1.0, -1.0),
                        corner(1.0, -1.0),
                        corner(1.0, 1.0),
                        corner(-1.0, 1.0),
                    ];
                    triangles.push([q[0], q[1], q[2]]);
                    triangles.push([q[0], q[2], q[3]]);
                }
            }
        }
        "disk" => {
            // DISK_RINGS rings of DISK_SEGMENTS segments each: a fan at the centre, then
            // quads, so that no triangle is a sliver across the disk (VALIDATION.md, "Mitsuba
            // XML scenes against Mitsuba 3", gives the speed of each).
            let point = |ring: usize, i: usize| {
                let angle =
                    std::f64::consts::TAU * (i % DISK_SEGMENTS) as f64 / DISK_SEGMENTS as f64;
                let r = ring as f64 / DISK_RINGS as f64;
                DVec3::new(r * angle.cos(), r * angle.sin(), 0.0)
            };
            for i in 0..DISK_SEGMENTS {
                triangles.push([DVec3::ZERO, point(1, i), point(1, i + 1)]);
                for ring in 1..DISK_RINGS {
                    let (a, b) = (point(ring, i), point(ring, i + 1));
                    let (c, d) = (point(ring + 1, i), point(ring + 1, i + 1));
                    triangles.push([a, c, d]);
                    triangles.push([a, d, b]);
                }
            }
        }
        "sphere" => {
            let radius = shape.float("radius", 1.0)?;
            let center = match shape.property("center") {
                None => DVec3::ZERO,
                Some(p) => match p.value {
                    Value::Vector(v) => v,
                    _ => bail!("{}: `center` is not a point", p.at),
                },
            };
            if !(radius > 0.0 && radius.is_finite()) {
                bail!("{}: a sphere's `radius` must be positive", shape.at);
            }
            let unit = crate::procedural::icosphere(SPHERE_LEVELS);
            triangles = (unit.iter())
                .map(|t| t.map(|p| center + radius * p.as_dvec3()))
                .collect();
            // Smooth shading, as the analytic sphere's normal.
            normals = Some(unit.iter().map(|t| t.map(|p| p.as_dvec3())).collect());
        }
        other => bail!(
            "{}: shape `{other}` is not supported yet (supported: obj, rectangle, cube, disk, sphere)",
            shape.at
        ),
    }
    let normal_matrix = to_world.inverse().transpose();
    let mirrored = to_world.determinant() < 0.0;
    for (i, corners) in triangles.iter().enumerate() {
        let mut positions = corners.map(|p| transform_point(&to_world, p).as_vec3());
        let mut vertex_normals = normals.as_ref().map(|n| {
            n[i].map(|v| {
                (normal_matrix.transform_vector3(v).normalize_or_zero()
                    * if flip { -1.0 } else { 1.0 })
                .as_vec3()
            })
        });
        // The front is the counter-clockwise side: a mirroring transform or flip_normals
        // turns it, so the winding is turned with it.
        if mirrored != flip {
            positions.swap(1, 2);
            if let Some(n) = vertex_normals.as_mut() {
                n.swap(1, 2);
            }
        }
        input.triangles.push(InputTriangle {
            positions,
            normals: vertex_normals,
            uvs: None,
            material: index,
        });
    }
    Ok(one_sided)
}

/// The material of `shape`: its area emitter and its BSDF (by default a grey `diffuse`, or
/// a black one on an emitter, as Mitsuba's); and whether the BSDF is one-sided.
fn material(shape: &Rc<Object>, visited: &mut Vec<Rc<Object>>) -> Result<(Material, bool)> {
    let mut emission = Vec3::ZERO;
    for emitter in shape.nested("emitter") {
        if emitter.plugin != "area" {
            bail!(
                "{}: emitter `{}` on a shape: only `area` emitters belong to shapes",
                emitter.at,
                emitter.plugin
            );
        }
        emission = colour(&emitter, "radiance", Role::Emission)?
            .ok_or_else(|| anyhow!("{}: an area emitter needs `radiance`", emitter.at))?;
        visited.push(emitter);
    }
    let bsdfs = shape.nested("bsdf");
    let one_sided = bsdfs.first().is_none_or(|bsdf| bsdf.plugin != "twosided");
    let bsdf = match bsdfs.first() {
        // Mitsuba's default (`shape.cpp`): a grey diffuse, black on an emitter.
        None => Bsdf::Lambertian {
            reflectance: Vec3::splat(if emission == Vec3::ZERO { 0.5 } else { 0.0 }),
        },
        Some(bsdf) => {
            visited.push(Rc::clone(bsdf));
            let inner = match bsdf.plugin.as_str() {
                "twosided" => {
                    let inner = bsdf.nested("bsdf");
                    let Some(first) = inner.first() else {
                        bail!("{}: twosided needs a BSDF inside", bsdf.at);
                    };
                    visited.push(Rc::clone(first));
                    Rc::clone(first)
                }
                _ => Rc::clone(bsdf),
            };
            scattering(&inner)?
        }
    };
    let material = Material {
        bsdf,
        ..Material::diffuse(Vec3::ZERO, emission)
    };
    // A dielectric has no back: both sides are interfaces.
    let one_sided = one_sided && !matches!(material.bsdf, Bsdf::Dielectric { .. });
    Ok((material, one_sided))
}

/// The wavepath BSDF of a Mitsuba BSDF plugin (inside any `twosided`).
fn scattering(bsdf: &Object) -> Result<Bsdf> {
    let white =
        |name| -> Result<Vec3> { Ok(colour(bsdf, name, Role::Reflectance)?.unwrap_or(Vec3::ONE)) };
    match bsdf.plugin.as_str() {
        "diffuse" => Ok(Bsdf::Lambertian {
            reflectance: colour(bsdf, "reflectance", Role::Reflectance)?
                .unwrap_or(Vec3::splat(0.5)),
        }),
        "dielectric" => {
            if white("specular_reflectance")? != Vec3::ONE {
                bail!(
                    "{}: a tinted `specular_reflectance` of a dielectric is not supported yet",
                    bsdf.at
                );
            }
            let inside = ior(bsdf, "int_ior", "bk7")?;
            let outside = ior(bsdf, "ext_ior", "air")?;
            Ok(Bsdf::Dielectric {
                ior: (inside / outside) as f32,
                transmission: white("specular_transmittance")?,
            })
        }
        "conductor" => match bsdf.string("material")?.unwrap_or("none") {
            "none" => Ok(Bsdf::Mirror {
                reflectance: white("specular_reflectance")?,
            }),
            named => bail!(
                "{}: conductor `{named}` is not supported yet (supported: material=\"none\", a perfect mirror)",
                bsdf.at
            ),
        },
        other => bail!(
            "{}: BSDF `{other}` is not supported yet (supported: diffuse, dielectric, conductor with material=\"none\", twosided)",
            bsdf.at
        ),
    }
}

/// The index of refraction `name` of `bsdf`: a number, or one of Mitsuba's named media.
fn ior(bsdf: &Object, name: &str, default: &str) -> Result<f64> {
    let Some(property) = bsdf.property(name) else {
        return named_ior(default, &bsdf.at.to_string());
    };
    match &property.value {
        Value::Float(v) if *v > 0.0 => Ok(*v),
        Value::String(medium) => named_ior(medium, &property.at.to_string()),
        _ => bail!(
            "{}: `{name}` must be a positive number or a medium's name",
            property.at
        ),
    }
}

/// One of Mitsuba's named indices of refraction.
fn named_ior(medium: &str, at: &str) -> Result<f64> {
    let lower = medium.to_ascii_lowercase();
    match NAMED_IOR.iter().find(|(known, _)| *known == lower) {
        Some((_, ior)) => Ok(*ior),
        None => bail!(
            "{at}: no medium `{medium}` (known: {})",
            (NAMED_IOR.iter())
                .map(|(known, _)| *known)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The colour property `name` of `object` as Mitsuba's RGB variants read it.
fn colour(object: &Object, name: &str, role: Role) -> Result<Option<Vec3>> {
    let Some(property) = object.property(name) else {
        return Ok(None);
    };
    let rgb = match &property.value {
        Value::Rgb(rgb) => *rgb,
        Value::Float(v) => super::spectrum::Spectrum::Uniform(*v).to_rgb(role).0,
        Value::Spectrum(s) => s.to_rgb(role).0,
        Value::Object(texture) => bail!(
            "{}: `{name}` as a texture (`{}`) is not supported yet",
            property.at,
            texture.plugin
        ),
        _ => bail!("{}: `{name}` is not a colour", property.at),
    };
    let rgb = DVec3::from(rgb).as_vec3();
    if !rgb.is_finite() || rgb.min_element() < 0.0 {
        bail!("{}: `{name}` must be finite and not negative", property.at);
    }
    Ok(Some(rgb))
}

/// The triangles of the OBJ at `path` (every object of the file, materials ignored, as
/// Mitsuba's `obj` shape reads it), and their vertex normals if every face has them.
fn obj_triangles(path: &Path) -> Result<(Vec<Corners>, Option<Vec<Corners>>)> {
    let options = tobj::LoadOptions {
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let (models, _) = tobj::load_obj(path, &options)
        .map_err(|e| anyhow!("{}: OBJ parse error: {e}", path.display()))?;
    let mut triangles = Vec::new();
    let mut normals = Vec::new();
    let mut all_normals = true;
    for model in &models {
        let mesh = &model.mesh;
        let point = |i: u32| -> Result<DVec3> {
            let i = i as usize * 3;
            let p = mesh
                .positions
                .get(i..i + 3)
                .ok_or_else(|| anyhow!("{}: a face index beyond the vertices", path.display()))?;
            Ok(DVec3::new(
                f64::from(p[0]),
                f64::from(p[1]),
                f64::from(p[2]),
            ))
        };
        for (f, face) in mesh.indices.chunks_exact(3).enumerate() {
            triangles.push([point(face[0])?, point(face[1])?, point(face[2])?]);
            let normal_indices = mesh.normal_indices.get(3 * f..3 * f + 3);
            match normal_indices {
                Some(n) if !mesh.normals.is_empty() => {
                    let normal = |i: u32| {
                        let i = i as usize * 3;
                        mesh.normals
                            .get(i..i + 3)
                            .map(|n| DVec3::new(f64::from(n[0]), f64::from(n[1]), f64::from(n[2])))
                    };
                    match (normal(n[0]), normal(n[1]), normal(n[2])) {
                        (Some(a), Some(b), Some(c)) => normals.push([a, b, c]),
                        _ => all_normals = false,
                    }
                }
                _ => all_normals = false,
            }
        }
    }
    Ok((triangles, all_normals.then_some(normals)))
}

/// Refuses the properties that no reader asked for, except those that do not change the
/// image, over the scene and every object converted.
fn refuse_unread(scene: &Object, visited: &[Rc<Object>]) -> Result<()> {
    let mut unread: Vec<String> = Vec::new();
    for object in std::iter::once(scene).chain(visited.iter().map(Rc::as_ref)) {
        // The harmless ones, read so that they are not listed.
        for name in HARMLESS {
            object.property(name);
        }
        unread.extend(
            object
                .unread()
                .into_iter()
                .map(|place| format!("{place} of {}", object.describe())),
        );
    }
    if !unread.is_empty() {
        bail!(
            "these parts of the scene would change the image and are not supported yet:\n  {}",
            unread.join("\n  ")
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Loads the XML `text` (beside a one-triangle `tri.obj`) as a scene.
    fn load_text(text: &str) -> Result<Scene> {
        let dir = tempfile::tempdir().expect("tempdir");
        std::fs::write(
            dir.path().join("tri.obj"),
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        )
        .expect("writes");
        let path = dir.path().join("scene.xml");
        std::fs::write(&path, text).expect("writes");
        load(&path, Hashing::OnRequest, &[])
    }

    const SCENE: &str = r#"<scene version="0.5.0">
  <integrator type="path"><integer name="maxDepth" value="5"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="90"/>
    <string name="fovAxis" value="x"/>
    <transform name="toWorld"><lookat origin="0 0 5" target="0 0 0" up="0 1 0"/></transform>
    <sampler type="independent"><integer name="sampleCount" value="32"/></sampler>
    <film type="hdrfilm">
      <integer name="width" value="200"/><integer name="height" value="100"/>
      <boolean name="highQualityEdges" value="true"/>
      <rfilter type="box"/>
    </film>
  </sensor>
  <bsdf type="twosided" id="grey"><bsdf type="diffuse"><rgb name="reflectance" value="0.2 0.4 0.6"/></bsdf></bsdf>
  <shape type="rectangle">
    <transform name="toWorld"><scale value="2"/><translate z="1"/></transform>
    <emitter type="area"><spectrum name="radiance" value="3"/></emitter>
  </shape>
  <shape type="cube"><ref id="grey"/></shape>
  <shape type="obj"><string name="filename" value="tri.obj"/><boolean name="flipNormals" value="true"/></shape>
</scene>
"#;

    #[test]
    fn a_scene_of_old_names_converts_with_mitsubas_meaning() {
        let scene = load_text(SCENE).expect("loads");
        assert_eq!((scene.width, scene.height, scene.spp), (200, 100, 32));
        assert_eq!(scene.max_depth, Some(4), "5 segments are 4 vertices");
        // fov 90 along x at 2:1 is atan(0.5) each side vertically.
        let vfov = 2.0 * 0.5f64.atan().to_degrees();
        assert!((f64::from(scene.view.vfov) - vfov).abs() < 1e-4);
        assert_eq!(scene.view.origin, Vec3::new(0.0, 0.0, 5.0));
        let input = &scene.input;
        assert_eq!(input.triangles.len(), 2 + 12 + 1);
        // The rectangle: scaled by 2, moved to z = 1, facing +z; the light's flat spectrum
        // is the sRGB of a flat spectrum (a little red).
        let light = &input.triangles[0];
        assert!(
            light
                .positions
                .iter()
                .all(|p| p.z == 1.0 && p.x.abs() == 2.0)
        );
        let e1 = light.positions[1] - light.positions[0];
        let e2 = light.positions[2] - light.positions[0];
        assert!(e1.cross(e2).z > 0.0);
        let emission = input.materials[light.material as usize].emission;
        let black = Bsdf::Lambertian {
            reflectance: Vec3::ZERO,
        };
        assert_eq!(
            input.materials[light.material as usize].bsdf, black,
            "an emitter's default"
        );
        assert!(emission.x > emission.y && emission.y > emission.z && emission.y > 2.5);
        // The cube's outward faces, its grey from the reference.
        let cube = &input.triangles[2..14];
        for t in cube {
            let centre = (t.positions[0] + t.positions[1] + t.positions[2]) / 3.0;
            let normal = (t.positions[1] - t.positions[0]).cross(t.positions[2] - t.positions[0]);
            assert!(normal.dot(centre) > 0.0, "{t:?}");
        }
        let grey = &input.materials[cube[0].material as usize];
        assert_eq!(
            grey.bsdf,
            wavepath_stages::material::bsdf::Bsdf::Lambertian {
                reflectance: Vec3::new(0.2, 0.4, 0.6)
            }
        );
        // flip_normals turns the triangle to face −z; the default BSDF is a 0.5 grey.
        let tri = &input.triangles[14];
        let normal =
            (tri.positions[1] - tri.positions[0]).cross(tri.positions[2] - tri.positions[0]);
        assert!(normal.z < 0.0);
        assert_eq!(
            input.materials[tri.material as usize].bsdf,
            wavepath_stages::material::bsdf::Bsdf::Lambertian {
                reflectance: Vec3::splat(0.5)
            }
        );
        // Two shapes have a one-sided BSDF.
        assert!(
            scene
                .warnings
                .iter()
                .any(|w| w.contains("2 shape(s) have a one-sided")),
            "{:?}",
            scene.warnings
        );
    }

    #[test]
    fn what_wavepath_cannot_honour_is_refused_where_it_is() {
        for (from, to, expected) in [
            (
                r#"<rfilter type="box"/>"#,
                r#"<rfilter type="mitchell"/>"#,
                "scene.xml:11:7: pixel filter `mitchell`",
            ),
            (
                r#"<bsdf type="diffuse">"#,
                r#"<bsdf type="roughplastic">"#,
                "scene.xml:14:35: BSDF `roughplastic`",
            ),
            (
                r#"<shape type="cube">"#,
                r#"<shape type="cylinder">"#,
                "shape `cylinder`",
            ),
            (
                r#"<integer name="maxDepth" value="5"/>"#,
                r#"<integer name="maxDepth" value="1"/>"#,
                "`max_depth` 1",
            ),
            (
                r#"<rgb name="reflectance""#,
                r#"<rgb name="reflectanse""#,
                "`reflectanse` of <bsdf type=\"diffuse\">",
            ),
            (
                r#"<sensor type="perspective">"#,
                r#"<sensor type="thinlens">"#,
                "sensor `thinlens`",
            ),
        ] {
            assert!(SCENE.contains(from), "{from}");
            let error = format!("{:#}", load_text(&SCENE.replace(from, to)).expect_err(to));
            assert!(error.contains(expected), "{to}: {error}");
        }
    }

    #[test]
    fn glass_and_mirrors_take_mitsubas_named_media_and_defaults() {
        let bsdf = |inner: &str| {
            let scene = SCENE.replace(
                r#"<shape type="cube"><ref id="grey"/></shape>"#,
                &format!(r#"<shape type="cube">{inner}</shape>"#),
            );
            load_text(&scene).map(|s| s.input.materials[1].bsdf)
        };
        let water =
            bsdf(r#"<bsdf type="dielectric"><string name="int_ior" value="Water"/></bsdf>"#)
                .expect("loads");
        assert_eq!(
            water,
            Bsdf::Dielectric {
                ior: (1.3330f64 / 1.000277) as f32,
                transmission: Vec3::ONE
            }
        );
        let glass = bsdf(r#"<bsdf type="dielectric"><float name="ext_ior" value="1"/></bsdf>"#)
            .expect("loads");
        assert_eq!(
            glass,
            Bsdf::Dielectric {
                ior: 1.5046,
                transmission: Vec3::ONE
            }
        );
        let mirror =
            bsdf(r#"<bsdf type="conductor"><rgb name="specular_reflectance" value="0.9"/></bsdf>"#)
                .expect("loads");
        assert_eq!(
            mirror,
            Bsdf::Mirror {
                reflectance: Vec3::splat(0.9)
            }
        );
        for (inner, expected) in [
            (
                r#"<bsdf type="conductor"><string name="material" value="Au"/></bsdf>"#,
                "conductor `Au`",
            ),
            (
                r#"<bsdf type="dielectric"><string name="int_ior" value="glass"/></bsdf>"#,
                "no medium `glass`",
            ),
            (
                r#"<bsdf type="dielectric"><rgb name="specular_reflectance" value="0.5"/></bsdf>"#,
                "tinted `specular_reflectance`",
            ),
        ] {
            let error = format!("{:#}", bsdf(inner).expect_err(inner));
            assert!(error.contains(expected), "{inner}: {error}");
        }
    }

    #[test]
    fn disks_and_spheres_are_tessellated_finely_enough() {
        let shapes = r#"<shape type="cube"><ref id="grey"/></shape>"#;
        let scene = SCENE.replace(shapes, r#"<shape type="disk"/><shape type="sphere"><float name="radius" value="2"/><point name="center" x="1" y="0" z="0"/></shape>"#);
        let scene = load_text(&scene).expect("loads");
        let area = |t: &InputTriangle| {
            let [a, b, c] = t.positions.map(|p| p.as_dvec3());
            0.5 * (b - a).cross(c - a).length()
        };
        let triangles = &scene.input.triangles;
        let disk_triangles = DISK_SEGMENTS * (2 * DISK_RINGS - 1);
        let disk: f64 = triangles[2..2 + disk_triangles].iter().map(area).sum();
        let sphere: f64 = triangles[2 + disk_triangles..triangles.len() - 1]
            .iter()
            .map(area)
            .sum();
        let disk_deficit = 1.0 - disk / std::f64::consts::PI;
        let sphere_deficit = 1.0 - sphere / (4.0 * std::f64::consts::PI * 4.0);
        assert!((0.0..3e-5).contains(&disk_deficit), "disk {disk_deficit}");
        assert!(
            (0.0..1e-4).contains(&sphere_deficit),
            "sphere {sphere_deficit}"
        );
        // Every vertex on the sphere of radius 2 about (1, 0, 0), facing out.
        for t in &triangles[2 + disk_triangles..triangles.len() - 1] {
            for p in t.positions {
                assert!(((p - Vec3::X).length() - 2.0).abs() < 1e-5);
            }
            let normal = (t.positions[1] - t.positions[0]).cross(t.positions[2] - t.positions[0]);
            assert!(normal.dot(t.positions[0] - Vec3::X) > 0.0);
        }
    }
}
