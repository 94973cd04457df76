//! Materials as the readers find them: base colours and base-colour textures of glTF
//! materials (images in a buffer view, in a data URI, or read beside the file by the reader's
//! resolver) and of FBX materials (embedded textures), decoded with the `image` crate (PNG,
//! JPEG). A texture that cannot be read is left out with a warning: the mesh is drawn with the
//! material's colour.

use crate::model::{Image, Material, Texture, Wrap};
use glam::Vec2;
use std::collections::HashMap;
use std::sync::Arc;

/// The largest encoded image read (bytes), and the most a decoded one may take.
const MAX_ENCODED_BYTES: usize = 256 << 20;
const MAX_DECODED_BYTES: u64 = 1 << 30;

/// Decodes an image (PNG or JPEG, told by its bytes) into a texture, scaled down to at most
/// [`Texture::MAX_SIDE`] on a side.
pub(crate) fn decode_texture(name: &str, bytes: &[u8], wrap: [Wrap; 2]) -> Result<Texture, String> {
    if bytes.len() > MAX_ENCODED_BYTES {
        return Err(format!("{} bytes is more than cyclify reads for an image", bytes.len()));
    }
    let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| format!("cannot tell the image format: {e}"))?;
    let mime = match reader.format() {
        Some(image::ImageFormat::Png) => "image/png",
        Some(image::ImageFormat::Jpeg) => "image/jpeg",
        Some(f) => return Err(format!("{f:?} images are not read (PNG and JPEG are)")),
        None => return Err("neither PNG nor JPEG".into()),
    };
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(MAX_DECODED_BYTES);
    reader.limits(limits);
    let decoded = reader.decode().map_err(|e| e.to_string())?;
    let decoded = if decoded.width().max(decoded.height()) > Texture::MAX_SIDE {
        decoded.resize(Texture::MAX_SIDE, Texture::MAX_SIDE, image::imageops::FilterType::Triangle)
    } else {
        decoded
    };
    let rgba = decoded.to_rgba8();
    let (w, h) = rgba.dimensions();
    let image = Image::new(w, h, rgba.into_raw()).map_err(|e| e.to_string())?;
    Ok(Texture {
        name: name.to_string(),
        encoded: Arc::from(bytes),
        mime: mime.to_string(),
        image: Arc::new(image),
        wrap,
    })
}

fn gltf_wrap(mode: gltf::texture::WrappingMode) -> Wrap {
    match mode {
        gltf::texture::WrappingMode::ClampToEdge => Wrap::Clamp,
        gltf::texture::WrappingMode::MirroredRepeat => Wrap::Mirror,
        gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
    }
}

/// The bytes of glTF image `image`: in a buffer view, a data URI, or read beside the file
/// (`resolved`, the reader's `GltfSource::images`).
fn gltf_image_bytes<'a>(
    image: &gltf::Image,
    buffers: &'a [Vec<u8>],
    resolved: &'a [Option<(Vec<u8>, String)>],
) -> Result<std::borrow::Cow<'a, [u8]>, String> {
    match image.source() {
        gltf::image::Source::View { view, .. } => {
            let data = buffers.get(view.buffer().index()).ok_or("its buffer is missing")?;
            let end = view.offset().checked_add(view.length()).ok_or("its buffer view overflows")?;
            data.get(view.offset()..end)
                .map(std::borrow::Cow::Borrowed)
                .ok_or_else(|| format!("buffer view {} runs past its buffer", view.index()))
        }
        gltf::image::Source::Uri { uri, .. } => match super::gltf::data_uri(uri) {
            Some(decoded) => decoded.map(std::borrow::Cow::Owned),
            None => resolved
                .get(image.index())
                .and_then(|r| r.as_ref())
                .map(|(bytes, _)| std::borrow::Cow::Borrowed(bytes.as_slice()))
                .ok_or_else(|| format!("'{uri}' was not read")),
        },
    }
}

/// The document's materials, in its order, and glTF's default material last (for primitives
/// without one); with the texture coordinate set each one's base-colour texture reads.
pub(crate) fn gltf_materials(
    document: &gltf::Document,
    buffers: &[Vec<u8>],
    resolved: &[Option<(Vec<u8>, String)>],
    warnings: &mut Vec<String>,
) -> (Vec<Material>, Vec<u32>) {
    let mut textures: HashMap<(usize, Option<usize>), Option<Arc<Texture>>> = HashMap::new();
    let mut out = Vec::new();
    let mut sets = Vec::new();
    for m in document.materials() {
        let pbr = m.pbr_metallic_roughness();
        let name = m.name().map(str::to_string).unwrap_or_else(|| format!("material{}", m.index().unwrap_or(0)));
        let mut texture = None;
        let mut set = 0;
        if let Some(info) = pbr.base_color_texture() {
            set = info.tex_coord();
            let t = info.texture();
            let image = t.source();
            let sampler = t.sampler();
            let key = (image.index(), sampler.index());
            texture = textures
                .entry(key)
                .or_insert_with(|| {
                    let label = image.name().map(str::to_string).unwrap_or_else(|| format!("image{}", image.index()));
                    let wrap = [gltf_wrap(sampler.wrap_s()), gltf_wrap(sampler.wrap_t())];
                    match gltf_image_bytes(&image, buffers, resolved).and_then(|b| decode_texture(&label, &b, wrap)) {
                        Ok(t) => Some(Arc::new(t)),
                        Err(e) => {
                            warnings.push(format!(
                                "material '{name}': its base-colour image '{label}': {e}; drawn untextured"
                            ));
                            None
                        }
                    }
                })
                .clone();
        }
        let base_color = pbr.base_color_factor();
        let base_color = if base_color.iter().all(|c| c.is_finite()) { base_color } else { [1.0; 4] };
        out.push(Material { name, base_color, base_color_texture: texture });
        sets.push(set);
    }
    out.push(Material::default());
    sets.push(0);
    (out, sets)
}

/// Texture coordinates of `count` vertices from a TEXCOORD accessor's flat values (two a
/// vertex); none where the accessor does not fit.
pub(crate) fn uvs_from(values: &[f64], width: usize, count: usize) -> Option<Vec<Vec2>> {
    (width == 2 && values.len() == 2 * count && values.iter().all(|v| v.is_finite()))
        .then(|| values.chunks_exact(2).map(|c| Vec2::new(c[0] as f32, c[1] as f32)).collect())
}

/// One FBX material: its base colour (ufbx maps the FBX diffuse colour and factor onto it) and
/// its base-colour texture when embedded (`texture.content`; a texture in a file beside the
/// FBX is not read here). `textures` caches decoded textures by element.
pub(crate) fn fbx_material(
    m: &ufbx::Material,
    textures: &mut HashMap<u32, Option<Arc<Texture>>>,
    warnings: &mut Vec<String>,
) -> Material {
    let name = m.element.name.to_string();
    let pbr = &m.pbr;
    let c = pbr.base_color.value_vec4;
    let factor = if pbr.base_factor.has_value { pbr.base_factor.value_vec4.x } else { 1.0 };
    let rgb = [c.x, c.y, c.z].map(|v| (v * factor) as f32);
    let alpha = if pbr.opacity.has_value { pbr.opacity.value_vec4.x as f32 } else { 1.0 };
    let base_color = if rgb.iter().all(|v| v.is_finite()) && alpha.is_finite() {
        [rgb[0], rgb[1], rgb[2], alpha.clamp(0.0, 1.0)]
    } else {
        [1.0; 4]
    };
    // A layered texture holds its file textures; the first is the base.
    let texture =
        [pbr.base_color.texture.as_ref(), m.fbx.diffuse_color.texture.as_ref()].into_iter().flatten().next().map(|t| {
            if t.type_ == ufbx::TextureType::Layered {
                t.file_textures.first().map(|f| &**f).unwrap_or(&**t)
            } else {
                &**t
            }
        });
    let base_color_texture = texture.and_then(|t| {
        textures
            .entry(t.element.element_id)
            .or_insert_with(|| {
                let label = if t.filename.is_empty() { t.element.name.to_string() } else { t.filename.to_string() };
                // Embedded: the texture's own content, or its video's.
                let content: &[u8] = if t.content.is_empty() {
                    t.video.as_ref().map_or(&[][..], |v| &v.content[..])
                } else {
                    &t.content[..]
                };
                if content.is_empty() {
                    warnings.push(format!(
                        "material '{name}': its texture '{label}' is not embedded in the file; drawn with its colour"
                    ));
                    return None;
                }
                let wrap =
                    [t.wrap_u, t.wrap_v].map(|w| if w == ufbx::WrapMode::Clamp { Wrap::Clamp } else { Wrap::Repeat });
                match decode_texture(&label, content, wrap) {
                    Ok(t) => Some(Arc::new(t)),
                    Err(e) => {
                        warnings.push(format!("material '{name}': its texture '{label}': {e}; drawn with its colour"));
                        None
                    }
                }
            })
            .clone()
    });
    Material { name, base_color, base_color_texture }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A PNG of the given texels, encoded by the `image` crate.
    fn png(w: u32, h: u32, texel: impl Fn(u32, u32) -> [u8; 4]) -> Vec<u8> {
        let img = image::RgbaImage::from_fn(w, h, |x, y| image::Rgba(texel(x, y)));
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, image::ImageFormat::Png).unwrap();
        out.into_inner()
    }

    #[test]
    fn a_png_decodes_to_its_texels_rows_from_the_top() {
        let bytes = png(3, 2, |x, y| [10 * x as u8, 100 * y as u8, 7, 255]);
        let t = decode_texture("t", &bytes, [Wrap::Repeat; 2]).unwrap();
        assert_eq!(t.mime, "image/png");
        assert_eq!((t.image.width(), t.image.height()), (3, 2));
        assert_eq!(t.image.texel(2, 0), [20, 0, 7, 255]);
        assert_eq!(t.image.texel(1, 1), [10, 100, 7, 255]);
        assert_eq!(&*t.encoded, bytes.as_slice());
    }

    #[test]
    fn a_large_image_is_scaled_down_and_garbage_is_an_error() {
        let bytes = png(Texture::MAX_SIDE * 2, 4, |_, _| [1, 2, 3, 255]);
        let t = decode_texture("big", &bytes, [Wrap::Repeat; 2]).unwrap();
        assert_eq!(t.image.width(), Texture::MAX_SIDE);
        assert!(decode_texture("junk", b"not an image at all", [Wrap::Repeat; 2]).is_err());
        let mut truncated = png(64, 64, |x, y| [x as u8, y as u8, 0, 255]);
        truncated.truncate(truncated.len() / 2);
        assert!(decode_texture("cut", &truncated, [Wrap::Repeat; 2]).is_err());
    }
}
