//! Materials as the readers find them: base colours, metallic and roughness factors and
//! base-colour textures of glTF materials (images in a buffer view, in a data URI, or read
//! beside the file by the reader's resolver) and of FBX materials (with their normal maps;
//! textures embedded or read beside the file by the reader's resolver), decoded with the
//! `image` crate (PNG, JPEG). A texture that cannot be read is left out with a warning: the
//! mesh is drawn with the material's colour.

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
        let factor = |v: f32| v.is_finite().then_some(v.clamp(0.0, 1.0));
        out.push(Material {
            name,
            base_color,
            base_color_texture: texture,
            // The normal map is not decoded: the view does not draw it, and a glTF is written
            // back as its own document, its materials untouched.
            normal_texture: None,
            metallic: factor(pbr.metallic_factor()),
            roughness: factor(pbr.roughness_factor()),
        });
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

/// Reads a texture's file beside the FBX: called with each name a texture gives for its file
/// (see [`fbx_texture_names`]), in order, until one is read; the error of the first is kept.
pub type FbxResolver<'a> = dyn FnMut(&str) -> Result<Vec<u8>, String> + 'a;

/// The names an FBX texture gives for its file, to be looked up in the FBX's folder: its
/// relative file name as written, then the last component of that and of its absolute file
/// name (a tool that moved the textures beside the file, or wrote the path of the machine it
/// ran on); each once, empty ones left out.
pub(crate) fn fbx_texture_names(relative: &str, absolute: &str) -> Vec<String> {
    let last = |s: &str| s.rsplit(['/', '\\']).next().unwrap_or("").to_string();
    let mut out: Vec<String> = Vec::new();
    for name in [relative.to_string(), last(relative), last(absolute)] {
        if !name.is_empty() && !out.contains(&name) {
            out.push(name);
        }
    }
    out
}

/// One FBX material: its base colour (ufbx maps the FBX diffuse colour and factor onto it),
/// its base-colour texture and normal map (embedded, or read beside the file by `resolve`),
/// and its metallic and roughness factors where the file states them (a PBR shader's; a
/// classic Lambert or Phong material is not metallic, and its roughness is ufbx's reading of
/// its shininess). `textures` caches decoded textures by element.
pub(crate) fn fbx_material(
    m: &ufbx::Material,
    textures: &mut HashMap<u32, Option<Arc<Texture>>>,
    resolve: &mut FbxResolver,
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
    let factor_of = |map: &ufbx::MaterialMap| {
        let v = map.value_vec4.x as f32;
        (map.has_value && v.is_finite()).then_some(v.clamp(0.0, 1.0))
    };
    let metallic = if m.features.metalness.enabled { factor_of(&pbr.metalness) } else { Some(0.0) };
    let roughness = factor_of(&pbr.roughness);
    let mut texture_of = |maps: [&ufbx::MaterialMap; 2], what: &str| {
        // A layered texture holds its file textures; the first is the base.
        let t = maps.into_iter().find_map(|map| map.texture.as_ref()).map(|t| {
            if t.type_ == ufbx::TextureType::Layered {
                t.file_textures.first().map(|f| &**f).unwrap_or(&**t)
            } else {
                &**t
            }
        })?;
        textures
            .entry(t.element.element_id)
            .or_insert_with(|| {
                let label = [&t.relative_filename, &t.absolute_filename, &t.element.name]
                    .into_iter()
                    .find(|s| !s.is_empty())
                    .map_or_else(String::new, |s| s.to_string());
                // Embedded: the texture's own content, or its video's; else the file beside.
                let embedded: &[u8] = if t.content.is_empty() {
                    t.video.as_ref().map_or(&[][..], |v| &v.content[..])
                } else {
                    &t.content[..]
                };
                let read;
                let content: &[u8] = if embedded.is_empty() {
                    let names = fbx_texture_names(&t.relative_filename, &t.absolute_filename);
                    let mut first_error = None;
                    let mut found = None;
                    for n in &names {
                        match resolve(n) {
                            Ok(bytes) => {
                                found = Some(bytes);
                                break;
                            }
                            Err(e) => {
                                first_error.get_or_insert(e);
                            }
                        }
                    }
                    match found {
                        Some(bytes) => {
                            read = bytes;
                            &read
                        }
                        None => {
                            let why = first_error.unwrap_or_else(|| "it names no file".into());
                            warnings.push(format!(
                                "material '{name}': its {what} '{label}' is neither embedded nor beside the file \
                                 ({why}); left out"
                            ));
                            return None;
                        }
                    }
                } else {
                    embedded
                };
                let wrap =
                    [t.wrap_u, t.wrap_v].map(|w| if w == ufbx::WrapMode::Clamp { Wrap::Clamp } else { Wrap::Repeat });
                match decode_texture(&label, content, wrap) {
                    Ok(t) => Some(Arc::new(t)),
                    Err(e) => {
                        warnings.push(format!("material '{name}': its {what} '{label}': {e}; left out"));
                        None
                    }
                }
            })
            .clone()
    };
    let base_color_texture = texture_of([&pbr.base_color, &m.fbx.diffuse_color], "base-colour texture");
    let normal_texture = texture_of([&pbr.normal_map, &m.fbx.normal_map], "normal map");
    Material { name, base_color, base_color_texture, normal_texture, metallic, roughness }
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
