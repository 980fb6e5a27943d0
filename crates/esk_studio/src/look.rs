//! How a glTF body looks in the viewport, which draws one colour per vertex: each primitive's
//! material base colour, its base colour texture sampled at the vertices' texture coordinates.

use std::collections::HashMap;

use esk_io::{GltfPrimitive, GltfScene, ImageSource, linear_to_srgb, srgb_to_linear};

/// The colour of a primitive without a material, or with a texture that cannot be read.
pub const UNTEXTURED: [u8; 3] = [190, 172, 150];

/// Per-vertex display colours (sRGB bytes) for a scene's primitives; decoded textures are kept
/// for the primitives that share them.
pub struct VertexColours<'a> {
    scene: &'a GltfScene,
    images: HashMap<usize, Option<image::RgbImage>>,
}

impl<'a> VertexColours<'a> {
    pub fn new(scene: &'a GltfScene) -> Self {
        Self { scene, images: HashMap::new() }
    }

    /// One colour per vertex of `primitive`.
    pub fn of(&mut self, primitive: &GltfPrimitive) -> Vec<[u8; 3]> {
        let count = primitive.positions.len();
        let look = &self.scene.look;
        let Some((factor, textured)) = primitive.material.and_then(|m| look.base_colour(m)) else {
            return vec![UNTEXTURED; count];
        };
        let factor = [factor[0], factor[1], factor[2]];
        let texture = textured
            .then(|| primitive.material.map(|m| &look.materials[m]["pbrMetallicRoughness"]))
            .flatten()
            .map(|pbr| &pbr["baseColorTexture"]);
        let sampled = texture.and_then(|texture| {
            let set = texture["texCoord"].as_u64().unwrap_or(0) as usize;
            let uvs = primitive.texcoords.get(set).filter(|uv| uv.len() == count)?;
            let source =
                look.textures.get(texture["index"].as_u64()? as usize)?["source"].as_u64()?;
            let image = self.image(source as usize)?;
            Some(uvs.iter().map(|uv| to_srgb(mul(from_srgb(texel(image, *uv)), factor))).collect())
        });
        sampled.unwrap_or_else(|| {
            // Without its texture a textured white material shows light grey, not white.
            let white = factor.iter().all(|c| *c >= 1.0);
            let colour = if textured && white { UNTEXTURED } else { to_srgb(factor) };
            vec![colour; count]
        })
    }

    fn image(&mut self, index: usize) -> Option<&image::RgbImage> {
        let scene = self.scene;
        self.images
            .entry(index)
            .or_insert_with(|| match &scene.look.images.get(index)?.source {
                ImageSource::Bytes(bytes) => {
                    image::load_from_memory(bytes).ok().map(|i| i.to_rgb8())
                }
                ImageSource::Missing { .. } => None,
            })
            .as_ref()
    }
}

/// The texel under `uv` (repeat wrapping, nearest), sRGB bytes.
fn texel(image: &image::RgbImage, [u, v]: [f32; 2]) -> [u8; 3] {
    let (width, height) = image.dimensions();
    let wrap = |t: f32, size: u32| {
        let t = if t.is_finite() { t - t.floor() } else { 0.0 };
        ((t * size as f32) as u32).min(size.saturating_sub(1))
    };
    image.get_pixel(wrap(u, width), wrap(v, height)).0
}

fn mul(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] * b[0], a[1] * b[1], a[2] * b[2]]
}

fn from_srgb(c: [u8; 3]) -> [f64; 3] {
    c.map(srgb_to_linear)
}

fn to_srgb(linear: [f64; 3]) -> [u8; 3] {
    linear.map(linear_to_srgb)
}
