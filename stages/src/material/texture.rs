//! Image textures: linear-RGB texels looked up bilinearly at texture coordinates.

use glam::{Vec2, Vec3};

/// A linear-RGB image addressed by texture coordinates (u, v) in [0, 1)², repeating
/// outside it; v = 0 is the image's bottom row (the OBJ convention).
#[derive(Clone, Debug)]
pub struct Texture {
    width: usize,
    height: usize,
    texels: Vec<Vec3>,
}

/// Why texels cannot make a texture.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TextureError {
    /// The texel count is not width × height, or the image is empty.
    #[error("texture of {0}x{1} needs {2} texels, got {3}")]
    Size(usize, usize, usize, usize),
}

impl Texture {
    /// A texture of `width` × `height` linear texels, row-major from the top row.
    pub fn new(width: usize, height: usize, texels: Vec<Vec3>) -> Result<Self, TextureError> {
        if width == 0 || height == 0 || texels.len() != width * height {
            return Err(TextureError::Size(
                width,
                height,
                width * height,
                texels.len(),
            ));
        }
        Ok(Self {
            width,
            height,
            texels,
        })
    }

    fn texel(&self, x: isize, y: isize) -> Vec3 {
        let x = x.rem_euclid(self.width as isize) as usize;
        let y = y.rem_euclid(self.height as isize) as usize;
        self.texels[y * self.width + x]
    }

    /// The bilinearly interpolated value at `uv` (texel centres at half-integers).
    #[inline(always)]
    pub fn bilinear(&self, uv: Vec2) -> Vec3 {
        if !uv.is_finite() {
            return self.texels[0];
        }
        let x = uv.x * self.width as f32 - 0.5;
        // v = 0 is the bottom row of the image.
        let y = (1.0 - uv.y) * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as isize, y0 as isize);
        let top = self.texel(x0, y0).lerp(self.texel(x0 + 1, y0), fx);
        let bottom = self.texel(x0, y0 + 1).lerp(self.texel(x0 + 1, y0 + 1), fx);
        top.lerp(bottom, fy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_hits_texel_centres_and_blends_between() {
        // 2×1: left black, right white.
        let t = Texture::new(2, 1, vec![Vec3::ZERO, Vec3::ONE]).expect("valid");
        assert_eq!(t.bilinear(Vec2::new(0.25, 0.5)), Vec3::ZERO);
        assert_eq!(t.bilinear(Vec2::new(0.75, 0.5)), Vec3::ONE);
        assert!((t.bilinear(Vec2::new(0.5, 0.5)) - Vec3::splat(0.5)).length() < 1e-6);
        // Repeats: u = 1.25 is u = 0.25.
        assert_eq!(t.bilinear(Vec2::new(1.25, 0.5)), Vec3::ZERO);
    }

    #[test]
    fn v_zero_is_the_bottom_row() {
        let t = Texture::new(1, 2, vec![Vec3::X, Vec3::Y]).expect("valid");
        assert_eq!(
            t.bilinear(Vec2::new(0.5, 0.75)),
            Vec3::X,
            "top row at high v"
        );
        assert_eq!(
            t.bilinear(Vec2::new(0.5, 0.25)),
            Vec3::Y,
            "bottom row at low v"
        );
    }
}
