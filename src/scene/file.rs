//! The `scene.toml` schema. Every key is documented in docs/scene-format.md ("`scene.toml`").

use serde::Deserialize;

/// A whole scene file.
#[derive(Debug, Default, Deserialize)]
pub struct SceneFile {
    /// The camera; when absent the camera frames the meshes' bounding box.
    pub camera: Option<CameraSection>,
    /// Image resolution.
    #[serde(default)]
    pub film: FilmSection,
    /// Sampling settings.
    #[serde(default)]
    pub render: RenderSection,
    /// The meshes; at least one.
    #[serde(default)]
    pub mesh: Vec<MeshSection>,
    /// Radiance from infinitely far away.
    pub environment: Option<EnvironmentSection>,
}

/// `[environment]`: a constant radiance, or a latitude–longitude EXR map (exactly one).
#[derive(Debug, Deserialize)]
pub struct EnvironmentSection {
    /// Constant radiance from every direction.
    pub radiance: Option<[f32; 3]>,
    /// A latitude–longitude EXR, relative to the scene file.
    pub file: Option<String>,
}

/// `[camera]`: a pinhole camera.
#[derive(Debug, Deserialize)]
pub struct CameraSection {
    /// Eye position.
    pub origin: [f32; 3],
    /// Point looked at.
    pub target: [f32; 3],
    /// Up direction (need not be orthogonal to the view direction).
    #[serde(default = "default_up")]
    pub up: [f32; 3],
    /// Vertical field of view in degrees.
    #[serde(default = "default_vfov")]
    pub vfov: f32,
}

/// `[film]`: resolution in pixels.
#[derive(Debug, Deserialize)]
pub struct FilmSection {
    /// Width in pixels.
    #[serde(default = "default_resolution")]
    pub width: i64,
    /// Height in pixels.
    #[serde(default = "default_resolution")]
    pub height: i64,
}

/// `[render]`: how many samples and which random sequence.
#[derive(Debug, Deserialize)]
pub struct RenderSection {
    /// Samples per pixel.
    #[serde(default = "default_spp")]
    pub spp: i64,
    /// Seed of the counter-based random numbers.
    #[serde(default)]
    pub seed: u64,
}

/// `[[mesh]]`: one OBJ file.
#[derive(Debug, Deserialize)]
pub struct MeshSection {
    /// Path of the OBJ, relative to the scene file; materials come from its `mtllib`.
    pub obj: String,
}

/// Default image width and height (also used for a bare OBJ).
pub const DEFAULT_RESOLUTION: i64 = 512;
/// Default samples per pixel.
pub const DEFAULT_SPP: i64 = 64;
/// Default vertical field of view, degrees.
pub const DEFAULT_VFOV: f32 = 40.0;

fn default_up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}
fn default_vfov() -> f32 {
    DEFAULT_VFOV
}
fn default_resolution() -> i64 {
    DEFAULT_RESOLUTION
}
fn default_spp() -> i64 {
    DEFAULT_SPP
}

impl Default for FilmSection {
    fn default() -> Self {
        Self {
            width: DEFAULT_RESOLUTION,
            height: DEFAULT_RESOLUTION,
        }
    }
}

impl Default for RenderSection {
    fn default() -> Self {
        Self {
            spp: DEFAULT_SPP,
            seed: 0,
        }
    }
}

/// Parses `text`, returning the scene and the dotted paths of keys the schema does not
/// know (for warnings: a typo should not silently fall back to a default).
pub fn parse(text: &str) -> Result<(SceneFile, Vec<String>), toml::de::Error> {
    let deserializer = toml::Deserializer::parse(text)?;
    let mut unknown = Vec::new();
    // serde_ignored writes `?` for the `Some` of an optional section: not part of the key.
    let scene = serde_ignored::deserialize(deserializer, |path| {
        unknown.push(path.to_string().replace(".?", ""))
    })?;
    Ok((scene, unknown))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn issue_schema_parses_exactly_as_written() {
        let text = r#"
[camera]
origin = [0.0, 0.0, 3.9]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
vfov = 39.3077          # degrees, vertical
[film]
width = 256
height = 256
[render]
spp = 256
seed = 0
[[mesh]]
obj = "cornell-box.obj" # relative to the scene.toml; materials come from its MTL
"#;
        let (scene, unknown) = parse(text).expect("parses");
        assert!(unknown.is_empty());
        assert_eq!(scene.film.width, 256);
        assert_eq!(scene.render.spp, 256);
        assert_eq!(scene.mesh[0].obj, "cornell-box.obj");
        assert!((scene.camera.expect("camera").vfov - 39.3077).abs() < 1e-6);
    }

    #[test]
    fn unknown_keys_are_reported() {
        let (_, unknown) =
            parse("[film]\nwidht = 3\n[[mesh]]\nobj = \"a.obj\"\ncolour = 1\n").expect("parses");
        assert_eq!(
            unknown,
            vec!["film.widht".to_string(), "mesh.0.colour".to_string()]
        );
    }
}
