//! What a mesh looks like: materials (a base colour, an optional base-colour texture and
//! normal map, metallic and roughness factors where the file states them), the images textures
//! hold, and the runs of a mesh's triangles each material covers.
//!
//! A [`Texture`] keeps the file's encoded image beside the decoded texels, so that a writer can
//! embed it as it was.

use std::sync::Arc;

/// An image decoded to 8-bit RGBA, rows from the top, the texels as the file stores them (a
/// colour texture's in sRGB).
///
/// # Invariants
/// `width` and `height` are at least 1 and `pixels` holds `4 * width * height` bytes.
#[derive(Clone, PartialEq, Eq)]
pub struct Image {
    width: u32,
    height: u32,
    pixels: Vec<u8>,
}

impl std::fmt::Debug for Image {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Image({}x{})", self.width, self.height)
    }
}

/// What is wrong with the parts of an image.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("an image of {width}x{height} needs {expected} bytes of RGBA, got {got}")]
pub struct ImageError {
    pub width: u32,
    pub height: u32,
    pub expected: usize,
    pub got: usize,
}

impl Image {
    pub fn new(width: u32, height: u32, pixels: Vec<u8>) -> Result<Image, ImageError> {
        let expected = 4 * width as usize * height as usize;
        if width == 0 || height == 0 || pixels.len() != expected {
            return Err(ImageError { width, height, expected, got: pixels.len() });
        }
        Ok(Image { width, height, pixels })
    }

    /// One texel of the given RGBA colour.
    pub fn solid(rgba: [u8; 4]) -> Image {
        Image { width: 1, height: 1, pixels: rgba.to_vec() }
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// RGBA, four bytes a texel, rows from the top.
    pub fn pixels(&self) -> &[u8] {
        &self.pixels
    }

    /// The texel at `(x, y)` (clamped to the image).
    pub fn texel(&self, x: u32, y: u32) -> [u8; 4] {
        let (x, y) = (x.min(self.width - 1), y.min(self.height - 1));
        let i = 4 * (y as usize * self.width as usize + x as usize);
        [self.pixels[i], self.pixels[i + 1], self.pixels[i + 2], self.pixels[i + 3]]
    }

    /// The image halved in both directions (2x2 texels averaged, an odd last row or column
    /// kept), at least 1x1: the next level of a mipmap chain.
    pub fn halved(&self) -> Image {
        let (w, h) = ((self.width / 2).max(1), (self.height / 2).max(1));
        let mut pixels = Vec::with_capacity(4 * w as usize * h as usize);
        for y in 0..h {
            for x in 0..w {
                let (x0, y0) = (2 * x, 2 * y);
                let texels =
                    [self.texel(x0, y0), self.texel(x0 + 1, y0), self.texel(x0, y0 + 1), self.texel(x0 + 1, y0 + 1)];
                for c in 0..4 {
                    let sum: u32 = texels.iter().map(|t| t[c] as u32).sum();
                    pixels.push(((sum + 2) / 4) as u8);
                }
            }
        }
        Image { width: w, height: h, pixels }
    }
}

/// How texture coordinates outside 0..1 are read.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Wrap {
    #[default]
    Repeat,
    Clamp,
    Mirror,
}

/// A texture: the image as the file encodes it (PNG or JPEG, for writers), its decoded texels
/// (for drawing) and how it wraps.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    pub name: String,
    /// The file's bytes of the image and their media type ("image/png", "image/jpeg").
    pub encoded: Arc<[u8]>,
    pub mime: String,
    /// The decoded texels (at most [`Texture::MAX_SIDE`] on a side: a larger image is scaled
    /// down for drawing; `encoded` keeps it whole).
    pub image: Arc<Image>,
    /// Across (u) and down (v).
    pub wrap: [Wrap; 2],
}

impl Texture {
    /// The largest side of a decoded image.
    pub const MAX_SIDE: u32 = 2048;
}

/// A material: what the view draws a part of a mesh with.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    /// Linear RGBA factor (glTF `baseColorFactor`; FBX diffuse colour times its factor).
    pub base_color: [f32; 4],
    /// Multiplies `base_color`, read at the mesh's texture coordinates.
    pub base_color_texture: Option<Arc<Texture>>,
    /// A tangent-space normal map (glTF `normalTexture`), read at the same coordinates.
    pub normal_texture: Option<Arc<Texture>>,
    /// glTF `metallicFactor` and `roughnessFactor` (0..1); `None` where the file states none.
    pub metallic: Option<f32>,
    pub roughness: Option<f32>,
}

impl Default for Material {
    /// glTF's default material: white, untextured.
    fn default() -> Self {
        Material {
            name: String::new(),
            base_color: [1.0; 4],
            base_color_texture: None,
            normal_texture: None,
            metallic: None,
            roughness: None,
        }
    }
}

/// A run of a mesh's triangle list drawn with one material.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MeshPart {
    /// The first index of the run in the mesh's index list (a multiple of 3), and how many.
    pub first_index: u32,
    pub index_count: u32,
    /// Index into the mesh's materials; `None`: the mesh has no materials.
    pub material: Option<usize>,
}
