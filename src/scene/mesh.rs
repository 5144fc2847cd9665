//! Triangle meshes ready for upload: flat vertex arrays, u32 indices, one material each.

use glam::{Mat3, Mat4, Vec3};

use super::file::{GroundDesc, MaterialDesc};

/// Axis-aligned bounding box. An empty box has `min > max` (see [`Aabb::EMPTY`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    /// The box that contains nothing; the identity of [`Aabb::union`].
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::INFINITY,
        max: Vec3::NEG_INFINITY,
    };

    /// The smallest box containing all `points` ([`Aabb::EMPTY`] for none).
    pub fn from_points(points: &[[f32; 3]]) -> Aabb {
        points.iter().fold(Aabb::EMPTY, |b, &p| {
            let p = Vec3::from(p);
            Aabb {
                min: b.min.min(p),
                max: b.max.max(p),
            }
        })
    }

    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    pub fn size(&self) -> Vec3 {
        self.max - self.min
    }

    /// The eight corners, in no particular order.
    pub fn corners(&self) -> [Vec3; 8] {
        std::array::from_fn(|i| {
            Vec3::new(
                if i & 1 == 0 { self.min.x } else { self.max.x },
                if i & 2 == 0 { self.min.y } else { self.max.y },
                if i & 4 == 0 { self.min.z } else { self.max.z },
            )
        })
    }
}

/// How texture coordinates outside [0, 1] are mapped (the glTF sampler's wrap modes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WrapMode {
    #[default]
    Repeat,
    MirroredRepeat,
    ClampToEdge,
}

/// A decoded texture: `width * height` texels of RGBA8, row 0 at the top (as stored in the
/// image file). glTF puts texture coordinate (0, 0) at that top-left texel, as Vulkan does, so
/// upload the rows as they are. Base-colour textures are sRGB-encoded, as glTF requires:
/// upload them with an `_SRGB` format.
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    pub rgba8: Vec<u8>,
    /// Wrap mode along u (glTF `wrapS`).
    pub wrap_u: WrapMode,
    /// Wrap mode along v (glTF `wrapT`).
    pub wrap_v: WrapMode,
}

/// glTF metallic-roughness material. The surface's base colour is `base_color` times the
/// texture sample (when there is a texture).
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// Linear RGBA factor.
    pub base_color: [f32; 4],
    pub roughness: f32,
    pub metallic: f32,
    /// Weight of the dielectric specular layer (see [`super::MaterialDesc::specular`]).
    pub specular: f32,
    pub base_color_texture: Option<Texture>,
}

impl Default for Material {
    /// For primitives without a glTF material: the scene file's default material (grey 0.8,
    /// fully rough, dielectric). This deliberately differs from glTF's default material,
    /// which is metallic, so that plain scanned models render as diffuse objects.
    fn default() -> Self {
        Material::from(MaterialDesc::default())
    }
}

impl From<MaterialDesc> for Material {
    fn from(desc: MaterialDesc) -> Self {
        let [r, g, b] = desc.base_color;
        Material {
            base_color: [r, g, b, 1.0],
            roughness: desc.roughness,
            metallic: desc.metallic,
            specular: desc.specular,
            base_color_texture: None,
        }
    }
}

/// One triangle list with one material. Front faces are counter-clockwise (glTF's rule).
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    pub name: String,
    pub positions: Vec<[f32; 3]>,
    /// Unit normals, one per vertex.
    pub normals: Vec<[f32; 3]>,
    /// Empty, or one per vertex.
    pub texcoords: Vec<[f32; 2]>,
    /// Linear RGB that multiplies the base colour (glTF `COLOR_0`): empty, or one per vertex.
    pub colors: Vec<[f32; 3]>,
    /// Three per triangle, each `< positions.len()`.
    pub indices: Vec<u32>,
    pub material: Material,
    pub bounds: Aabb,
    pub casts_shadow: bool,
    pub is_ground: bool,
}

impl Mesh {
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Applies an affine transform: positions by `m`, normals by its normal matrix (inverse
    /// transpose). A mirroring transform (negative determinant) also reverses each triangle's
    /// winding so front faces stay counter-clockwise. The caller makes sure `m` is invertible.
    pub fn transform(&mut self, m: Mat4) {
        let normal_matrix = Mat3::from_mat4(m).inverse().transpose();
        for p in &mut self.positions {
            *p = m.transform_point3(Vec3::from(*p)).into();
        }
        for n in &mut self.normals {
            *n = (normal_matrix * Vec3::from(*n))
                .try_normalize()
                .unwrap_or(Vec3::Y)
                .into();
        }
        if m.determinant() < 0.0 {
            for triangle in self.indices.chunks_exact_mut(3) {
                triangle.swap(1, 2);
            }
        }
        self.bounds = Aabb::from_points(&self.positions);
    }

    /// Appends `other`'s geometry (its material is dropped). An attribute only one side has is
    /// filled in on the other: texture coordinates (0, 0), colours white.
    pub fn append(&mut self, other: Mesh) {
        let base = self.positions.len() as u32;
        let (ours, theirs) = (self.positions.len(), other.positions.len());
        append_attribute(&mut self.texcoords, other.texcoords, ours, theirs, [0.0; 2]);
        append_attribute(&mut self.colors, other.colors, ours, theirs, [1.0; 3]);
        self.positions.extend(other.positions);
        self.normals.extend(other.normals);
        self.indices.extend(other.indices.iter().map(|i| i + base));
        self.bounds = self.bounds.union(&other.bounds);
    }
}

/// `theirs` (for `their_count` vertices, or empty) after `ours` (for `our_count`, or empty),
/// filling whichever side is empty with `fill` when the other is not.
fn append_attribute<T: Copy>(
    ours: &mut Vec<T>,
    mut theirs: Vec<T>,
    our_count: usize,
    their_count: usize,
    fill: T,
) {
    if ours.is_empty() && theirs.is_empty() {
        return;
    }
    ours.resize(our_count, fill);
    theirs.resize(their_count, fill);
    ours.extend(theirs);
}

/// Area-weighted vertex normals: each vertex gets the normalised sum of the (unnormalised)
/// cross products of its triangles, whose length is twice the triangle's area. A vertex of
/// only degenerate triangles gets +Y.
pub fn area_weighted_normals(positions: &[[f32; 3]], indices: &[u32]) -> Vec<[f32; 3]> {
    let mut sums = vec![Vec3::ZERO; positions.len()];
    for triangle in indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|k| Vec3::from(positions[triangle[k] as usize]));
        let face = (b - a).cross(c - a);
        for &i in triangle {
            sums[i as usize] += face;
        }
    }
    sums.into_iter()
        .map(|n| n.try_normalize().unwrap_or(Vec3::Y).into())
        .collect()
}

/// The ground plane as two triangles facing +Y, with the albedo as a diffuse material.
/// Texture coordinates run over [0, 1] across the square.
pub fn ground_mesh(ground: &GroundDesc) -> Mesh {
    let half = 0.5 * ground.size;
    let y = ground.height;
    let positions = vec![
        [-half, y, -half],
        [-half, y, half],
        [half, y, half],
        [half, y, -half],
    ];
    Mesh {
        name: "ground".to_owned(),
        bounds: Aabb::from_points(&positions),
        normals: vec![[0.0, 1.0, 0.0]; 4],
        texcoords: vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]],
        colors: Vec::new(),
        positions,
        indices: vec![0, 1, 2, 0, 2, 3],
        material: Material::from(MaterialDesc {
            base_color: ground.albedo,
            roughness: 1.0,
            metallic: 0.0,
            // The ground is a diffuse albedo, as in the reference renders.
            specular: 0.0,
        }),
        // A plane under everything has nothing to shadow.
        casts_shadow: false,
        is_ground: true,
    }
}
