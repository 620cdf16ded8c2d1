//! The renderable scene: a posed mesh's triangles in BVH order, the obvhs BVH2 over them
//! (built once, refit per frame) flattened for our traversal, and the materials and textures.
//! Building and refitting the tree is `bvh`'s job; this file holds the scene and its queries.

mod bvh;

use std::sync::OnceLock;

use glam::{Vec2, Vec3, Vec3A, Vec4};
use obvhs::bvh2::Bvh2;

use super::brdf::SurfaceMaterial;
use super::packet;
use super::traverse::{self, FlatNode, Hit, Ray, TriangleGroup, TrianglePositions};
use crate::avatar::{Material, PosedMesh, Texture, Topology};
pub use bvh::BuildPreset;

/// How a material is shaded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ShadingModel {
    /// glTF metallic-roughness.
    #[default]
    Gltf,
    /// Pure Lambert with albedo = base colour (analytic tests).
    Lambert,
}

/// Everything the integrators need to know about a hit point.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    /// World position.
    pub position: Vec3A,
    /// Geometric normal, on the side the ray came from.
    pub geometric_normal: Vec3A,
    /// Interpolated shading normal, on the same side as `geometric_normal`.
    pub shading_normal: Vec3A,
    /// Material after textures and vertex colour.
    pub material: SurfaceMaterial,
    /// Index of the material (for the id AOV).
    pub material_index: u32,
}

/// A scene ready for tracing. Build once per topology, then [`Scene::update`] per posed frame.
#[derive(Clone)]
pub struct Scene {
    /// obvhs's tree with the boxes of the pose it was built for.
    bvh: Bvh2,
    /// The same tree refit to the current pose, made on first use (only the reference
    /// traversal [`Scene::intersect_with_obvhs`] needs it).
    bvh_current: OnceLock<Bvh2>,
    nodes: Vec<FlatNode>,
    groups: Vec<TriangleGroup>,
    triangles: Vec<TrianglePositions>,
    /// BVH slot → index into `topology.triangles`.
    order: Vec<u32>,
    /// BVH slot → its triangle's vertex indices (`topology.triangles` in BVH order).
    slot_vertices: Vec<[u32; 3]>,
    /// The box around each triangle group, kept by [`Scene::update`].
    group_bounds: Vec<(Vec3A, Vec3A)>,
    topology: Topology,
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    materials: Vec<Material>,
    models: Vec<ShadingModel>,
    textures: Vec<Texture>,
    bounds: (Vec3, Vec3),
}

impl std::fmt::Debug for Scene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scene")
            .field("triangles", &self.triangles.len())
            .field("nodes", &self.nodes.len())
            .field("materials", &self.materials.len())
            .finish_non_exhaustive()
    }
}

impl Scene {
    /// Builds the BVH over `posed` with the default preset.
    #[must_use]
    pub fn build(
        topology: &Topology,
        posed: &PosedMesh,
        materials: &[Material],
        textures: &[Texture],
    ) -> Self {
        Self::build_with(topology, posed, materials, textures, BuildPreset::default())
    }

    /// Builds with a chosen obvhs preset.
    #[must_use]
    pub fn build_with(
        topology: &Topology,
        posed: &PosedMesh,
        materials: &[Material],
        textures: &[Texture],
        preset: BuildPreset,
    ) -> Self {
        let mut materials = materials.to_vec();
        let max_material = topology.triangle_materials.iter().copied().max().map_or(0, |m| m as usize + 1);
        if materials.len() < max_material.max(1) {
            materials.resize(max_material.max(1), Material::default());
        }
        let mut scene = Self {
            bvh: Bvh2::default(),
            bvh_current: OnceLock::new(),
            nodes: Vec::new(),
            groups: Vec::new(),
            triangles: Vec::new(),
            order: Vec::new(),
            slot_vertices: Vec::new(),
            group_bounds: Vec::new(),
            topology: topology.clone(),
            positions: posed.positions.clone(),
            normals: posed.normals.clone(),
            models: vec![ShadingModel::Gltf; materials.len()],
            materials,
            textures: textures.to_vec(),
            bounds: posed.bounds().unwrap_or((Vec3::ZERO, Vec3::ZERO)),
        };
        scene.rebuild_bvh(preset);
        scene
    }

    /// Sets how material `index` is shaded.
    pub fn set_shading_model(&mut self, index: usize, model: ShadingModel) {
        if let Some(m) = self.models.get_mut(index) {
            *m = model;
        }
    }

    /// The triangle count.
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.topology.triangles.len()
    }

    /// World bounds of the current pose.
    #[must_use]
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.bounds
    }

    /// The closest hit along `ray`.
    #[must_use]
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        traverse::closest_hit(&self.nodes, &self.groups, ray)
    }

    /// Whether anything blocks `ray` within its range.
    #[must_use]
    pub fn occluded(&self, ray: &Ray) -> bool {
        traverse::occluded(&self.nodes, &self.groups, ray)
    }

    /// The closest hit of each ray, traced in packets (see `render/packet.rs`): the same answers as
    /// [`Scene::intersect`] ray by ray, faster when neighbouring rays are coherent.
    pub fn intersect_many(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        packet::closest_hits(&self.nodes, &self.groups, rays, hits);
    }

    /// Whether each ray is blocked, traced in packets: the same answers as [`Scene::occluded`].
    pub fn occluded_many(&self, rays: &[Ray], blocked: &mut [bool]) {
        packet::occluded(&self.nodes, &self.groups, rays, blocked);
    }

    /// The closest hit by testing every triangle, no BVH: the least `(t, slot)`, which every
    /// traversal must return (the reference tests check them against).
    #[must_use]
    pub fn intersect_brute_force(&self, ray: &Ray) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        for (slot, tri) in self.triangles.iter().enumerate() {
            if let Some((t, b1, b2)) = traverse::intersect_any_axis(tri, ray, ray.tmax) {
                let hit = Hit { t, slot: slot as u32, b1, b2 };
                if best.is_none_or(|b| t < b.t || (t == b.t && hit.slot < b.slot)) {
                    best = Some(hit);
                }
            }
        }
        best
    }

    /// The closest hit found by obvhs's own `Bvh2::ray_traverse` with our triangle test: the
    /// reference our traversal is checked against.
    #[must_use]
    pub fn intersect_with_obvhs(&self, ray: &Ray) -> Option<Hit> {
        if self.order.is_empty() {
            return None;
        }
        let obvhs_ray = obvhs::ray::Ray::new(ray.origin, ray.direction, ray.tmin, ray.tmax);
        let mut hit = obvhs::ray::RayHit::none();
        let mut best = None;
        self.bvh_for_current_pose().ray_traverse(obvhs_ray, &mut hit, |r, slot| {
            match traverse::intersect_any_axis(&self.triangles[slot], ray, r.tmax) {
                Some((t, b1, b2)) => {
                    best = Some(Hit { t, slot: slot as u32, b1, b2 });
                    t
                }
                None => f32::INFINITY,
            }
        });
        best.filter(|h| h.t == hit.t)
    }

    /// Shading data at `hit` of `ray`.
    #[must_use]
    pub fn surface(&self, ray: &Ray, hit: &Hit) -> SurfacePoint {
        let tri = self.order[hit.slot as usize] as usize;
        let [i0, i1, i2] = self.topology.triangles[tri].map(|i| i as usize);
        let p = self.triangles[hit.slot as usize].0;
        let b0 = 1.0 - hit.b1 - hit.b2;
        let position = p[0] * b0 + p[1] * hit.b1 + p[2] * hit.b2;
        let mut geometric = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        if geometric.dot(ray.direction) > 0.0 {
            geometric = -geometric;
        }
        let n = &self.normals;
        let mut shading = if n.len() == self.positions.len() {
            (Vec3A::from(n[i0]) * b0 + Vec3A::from(n[i1]) * hit.b1 + Vec3A::from(n[i2]) * hit.b2)
                .normalize_or_zero()
        } else {
            Vec3A::ZERO
        };
        if shading == Vec3A::ZERO {
            shading = geometric;
        } else if shading.dot(geometric) < 0.0 {
            shading = -shading;
        }
        let material_index = self.topology.triangle_materials.get(tri).copied().unwrap_or(0);
        let material = &self.materials[(material_index as usize).min(self.materials.len() - 1)];
        let interpolate4 = |values: &[Vec4], default: Vec4| {
            if values.len() == self.positions.len() {
                values[i0] * b0 + values[i1] * hit.b1 + values[i2] * hit.b2
            } else {
                default
            }
        };
        let uvs = &self.topology.uvs;
        let uv = if uvs.len() == self.positions.len() {
            uvs[i0] * b0 + uvs[i1] * hit.b1 + uvs[i2] * hit.b2
        } else {
            Vec2::ZERO
        };
        let texel = material
            .base_color_texture
            .and_then(|t| self.textures.get(t))
            .map_or(Vec4::ONE, |t| t.sample(uv));
        let color = material.base_color_factor * texel * interpolate4(&self.topology.colors, Vec4::ONE);
        SurfacePoint {
            position,
            geometric_normal: geometric,
            shading_normal: shading,
            material: SurfaceMaterial {
                base_color: color.truncate(),
                metallic: material.metallic.clamp(0.0, 1.0),
                roughness: material.roughness.clamp(0.0, 1.0),
                lambert_only: self.models[(material_index as usize).min(self.models.len() - 1)]
                    == ShadingModel::Lambert,
            },
            material_index,
        }
    }
}
