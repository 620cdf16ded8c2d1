//! The renderable scene: a posed mesh's triangles in BVH order, the obvhs BVH2 over them
//! (built once, refit per frame) flattened for our traversal, and the materials and textures.

use std::sync::OnceLock;

use glam::{Vec2, Vec3, Vec3A, Vec4};
use obvhs::aabb::Aabb;
use obvhs::bvh2::node::Bvh2Node;
use obvhs::bvh2::{leaf_collapser::collapse, reinsertion::ReinsertionOptimizer, Bvh2};
use obvhs::ploc::PlocBuilder;
use obvhs::BvhBuildParams;

use super::brdf::SurfaceMaterial;
use super::packet;
use super::traverse::{self, ChildRef, FlatNode, Hit, Ray, TriangleGroup, TrianglePositions};
use crate::avatar::{Material, PosedMesh, Texture, Topology};

/// An obvhs builder preset (see obvhs's `BvhBuildParams`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BuildPreset {
    /// `very_fast_build`: PLOC search distance 1, little reinsertion.
    #[default]
    VeryFast,
    /// `fast_build`.
    Fast,
    /// `medium_build` (about Embree's build time).
    Medium,
    /// `slow_build` without its pre-splitting (refits need one box per triangle).
    Slow,
}

impl BuildPreset {
    fn params(self) -> BvhBuildParams {
        match self {
            BuildPreset::VeryFast => BvhBuildParams::very_fast_build(),
            BuildPreset::Fast => BvhBuildParams::fast_build(),
            BuildPreset::Medium => BvhBuildParams::medium_build(),
            BuildPreset::Slow => BvhBuildParams::slow_build(),
        }
    }
}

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
        scene.rebuild_bvh_with(preset.params());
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

    fn triangle_aabbs(&self) -> Vec<Aabb> {
        self.topology
            .triangles
            .iter()
            .map(|t| {
                let p = t.map(|i| Vec3A::from(self.positions[i as usize]));
                Aabb::new(p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]))
            })
            .collect()
    }

    /// Rebuilds the BVH from scratch for the current positions (the alternative to refitting).
    fn rebuild_bvh(&mut self, preset: BuildPreset) {
        self.rebuild_bvh_with(preset.params());
    }

    fn rebuild_bvh_with(&mut self, params: BvhBuildParams) {
        let n = self.topology.triangles.len();
        if n == 0 {
            self.bvh = Bvh2::default();
            self.order.clear();
            self.slot_vertices.clear();
            self.triangles.clear();
            self.nodes.clear();
            self.groups.clear();
            return;
        }
        let aabbs = self.triangle_aabbs();
        // The builder steps of obvhs's `build_bvh2`, without its debug-build validation pass
        // (HashSet-heavy, seconds per frame in tests).
        let mut bvh = PlocBuilder::with_capacity(n).build(
            params.ploc_search_distance,
            &aabbs,
            (0..n as u32).collect(),
            params.sort_precision,
            params.search_depth_threshold,
        );
        let mut reinsertion = ReinsertionOptimizer::default();
        reinsertion.run(&mut bvh, params.reinsertion_batch_ratio, None);
        collapse(
            &mut bvh,
            params.max_prims_per_leaf.clamp(1, ChildRef::MAX_LEAF),
            params.collapse_traversal_cost,
        );
        reinsertion.run(
            &mut bvh,
            params.reinsertion_batch_ratio * params.post_collapse_reinsertion_batch_ratio_multiplier,
            None,
        );
        self.order = bvh.primitive_indices.clone();
        self.slot_vertices = self.order.iter().map(|&t| self.topology.triangles[t as usize]).collect();
        self.bvh = bvh;
        self.bvh_current = OnceLock::new();
        self.update_triangles();
        self.flatten();
    }

    /// Re-reads the triangles in BVH order from the positions, in place (a fresh 1.5 MB
    /// allocation per frame cost a quarter of the refit).
    fn update_triangles(&mut self) {
        let pos = &self.positions;
        self.triangles.resize(self.slot_vertices.len(), TrianglePositions::default());
        for (triangle, vertices) in self.triangles.iter_mut().zip(&self.slot_vertices) {
            *triangle = TrianglePositions(vertices.map(|i| Vec3A::from(pos[i as usize])));
        }
    }

    /// Copies the obvhs nodes into flat two-child nodes, depth first, so a parent's near child
    /// usually sits next to it in memory.
    fn flatten(&mut self) {
        self.nodes.clear();
        self.groups.clear();
        let Some(root) = self.bvh.nodes.first() else { return };
        let (groups, triangles) = (&mut self.groups, &self.triangles);
        let mut reference = |n: &Bvh2Node| {
            if n.is_leaf() {
                let first = groups.len() as u32;
                let end = n.first_index + n.prim_count;
                for start in (n.first_index..end).step_by(4) {
                    let slots: [u32; 4] = std::array::from_fn(|i| (start + i as u32).min(end - 1));
                    groups.push(TriangleGroup::new(&slots[..(end - start).min(4) as usize], triangles));
                }
                ChildRef::leaf(first, groups.len() as u32 - first)
            } else {
                ChildRef::inner(0)
            }
        };
        let unfitted = [FlatNode::EMPTY_BOX; 2];
        if root.is_leaf() {
            self.nodes.push(FlatNode::new(unfitted, [reference(root), ChildRef::leaf(0, 1)]));
            self.fit_boxes();
            return;
        }
        // (obvhs inner node, flat index of the parent, which child slot of it) work list.
        let mut pending = vec![(0usize, u32::MAX, 0usize)];
        while let Some((obvhs_index, parent, slot)) = pending.pop() {
            let node = self.bvh.nodes[obvhs_index];
            let flat_index = self.nodes.len() as u32;
            if parent != u32::MAX {
                self.nodes[parent as usize].set_child(slot, ChildRef::inner(flat_index));
            }
            let a = self.bvh.nodes[node.first_index as usize];
            let b = self.bvh.nodes[node.first_index as usize + 1];
            self.nodes.push(FlatNode::new(unfitted, [reference(&a), reference(&b)]));
            // Push b first so a (its sibling) is laid out right after the parent.
            if !b.is_leaf() {
                pending.push((node.first_index as usize + 1, flat_index, 1));
            }
            if !a.is_leaf() {
                pending.push((node.first_index as usize, flat_index, 0));
            }
        }
        self.fit_boxes();
    }

    /// Moves the vertices to a new pose of the same topology and refits the tree in place (see
    /// [`Scene::fit_boxes`]): far cheaper than a rebuild, with no traversal loss for morphs
    /// (benches/render.rs, `bvh_update`).
    ///
    /// # Panics
    /// If `posed` has a different vertex count than the topology it was built with.
    pub fn update(&mut self, posed: &PosedMesh) {
        assert_eq!(posed.positions.len(), self.positions.len(), "update needs the same topology");
        self.positions.clone_from(&posed.positions);
        self.normals.clone_from(&posed.normals);
        self.bounds = posed.bounds().unwrap_or((Vec3::ZERO, Vec3::ZERO));
        self.bvh_current = OnceLock::new();
        if self.order.is_empty() {
            return;
        }
        self.update_triangles();
        self.fit_boxes();
    }

    /// Fits every box of the flat tree to the current triangles: each group re-reads its
    /// triangles and reports their box, a leaf's box is its groups' box grown by two ulps (so a
    /// ray lying in a face's plane still enters, see `traverse::padded`), and inner nodes are
    /// fitted from the last to the first (children come after their parent) as the union of
    /// their children's boxes.
    fn fit_boxes(&mut self) {
        self.group_bounds.clear();
        self.group_bounds.extend(self.groups.iter_mut().map(|g| g.refresh(&self.triangles)));
        // A single-leaf tree's second child is the empty box, which stays empty.
        let children_to_fit = if self.bvh.nodes[0].is_leaf() { 1 } else { 2 };
        for i in (0..self.nodes.len()).rev() {
            let children = self.nodes[i].children();
            let fit = |slot: usize| {
                let child = children[slot];
                let (first, count) = (child.index() as usize, child.count() as usize);
                if slot >= children_to_fit {
                    FlatNode::EMPTY_BOX
                } else if count == 0 {
                    self.nodes[first].union_box()
                } else {
                    traverse::padded(
                        self.group_bounds[first..first + count]
                            .iter()
                            .fold((Vec3A::INFINITY, Vec3A::NEG_INFINITY), |(lo, hi), (a, b)| {
                                (lo.min(*a), hi.max(*b))
                            }),
                    )
                }
            };
            // One whole-node store: lane-by-lane writes stalled the next read of the node.
            self.nodes[i] = FlatNode::new([fit(0), fit(1)], children);
        }
    }

    /// obvhs's tree with its boxes fitted to the current triangles.
    fn bvh_for_current_pose(&self) -> &Bvh2 {
        self.bvh_current.get_or_init(|| {
            let mut bvh = self.bvh.clone();
            for i in 0..bvh.nodes.len() {
                let node = bvh.nodes[i];
                if node.is_leaf() {
                    let mut aabb = Aabb::empty();
                    for slot in node.first_index..node.first_index + node.prim_count {
                        for v in self.triangles[slot as usize].0 {
                            aabb.extend(v);
                        }
                    }
                    bvh.nodes[i].set_aabb(aabb);
                }
            }
            bvh.refit_all();
            bvh
        })
    }

    /// Moves the vertices and rebuilds the BVH from scratch (for comparison with [`Scene::update`]).
    pub fn rebuild(&mut self, posed: &PosedMesh, preset: BuildPreset) {
        self.positions.clone_from(&posed.positions);
        self.normals.clone_from(&posed.normals);
        self.bounds = posed.bounds().unwrap_or((Vec3::ZERO, Vec3::ZERO));
        self.rebuild_bvh(preset);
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

    /// The closest hit of each ray, traced in packets (see [`packet`]): the same answers as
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::shapes;

    /// The vertices under child `slot` of flat node `i`.
    fn subtree_vertices(scene: &Scene, i: usize, slot: usize, out: &mut Vec<Vec3A>) {
        let child = scene.nodes[i].children()[slot];
        let (first, count) = (child.index() as usize, child.count() as usize);
        if count == 0 {
            subtree_vertices(scene, first, 0, out);
            subtree_vertices(scene, first, 1, out);
        } else {
            for group in &scene.groups[first..first + count] {
                for slot in group.slots() {
                    out.extend(scene.triangles[slot as usize].0);
                }
            }
        }
    }

    #[test]
    fn refit_boxes_hold_their_triangles_tightly() {
        let (topology, posed) = shapes::bumpy_sphere(5_000);
        let moved = PosedMesh {
            positions: posed
                .positions
                .iter()
                .map(|p| Vec3::new(p.x * 1.3 + 0.2 * p.y, p.y * 0.7, p.z))
                .collect(),
            normals: posed.normals.clone(),
        };
        let mut scene = Scene::build(&topology, &posed, &[Material::default()], &[]);
        let built_nodes = scene.nodes.clone();
        scene.update(&moved);
        assert_ne!(scene.nodes, built_nodes, "the boxes moved");
        for i in 0..scene.nodes.len() {
            for slot in 0..2 {
                let mut vertices = Vec::new();
                subtree_vertices(&scene, i, slot, &mut vertices);
                let lo = vertices.iter().fold(Vec3A::INFINITY, |m, v| m.min(*v));
                let hi = vertices.iter().fold(Vec3A::NEG_INFINITY, |m, v| m.max(*v));
                let (box_lo, box_hi) = scene.nodes[i].child_box(slot);
                let slack = lo.abs().max(hi.abs()) * (4.0 * f32::EPSILON) + Vec3A::splat(1e-30);
                assert!(
                    box_lo.cmple(lo).all() && box_hi.cmpge(hi).all(),
                    "node {i}.{slot} holds its triangles"
                );
                assert!(
                    (lo - box_lo).cmple(slack).all() && (box_hi - hi).cmple(slack).all(),
                    "node {i}.{slot} is tight"
                );
            }
        }
        // Refitting in place gives the boxes a fresh flat copy of the same tree gets.
        let mut fresh = scene.clone();
        fresh.flatten();
        assert_eq!(scene.nodes, fresh.nodes);
        assert_eq!(scene.groups, fresh.groups);
        // A tree that is a single leaf keeps its empty second box.
        let one = Topology { triangles: vec![[0, 1, 2]], triangle_materials: vec![0], ..Topology::default() };
        let one_posed =
            PosedMesh { positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y], normals: vec![Vec3::Z; 3] };
        let mut tiny = Scene::build(&one, &one_posed, &[Material::default()], &[]);
        assert!(tiny.bvh.nodes[0].is_leaf(), "one triangle makes one leaf");
        let before = tiny.nodes.clone();
        tiny.update(&one_posed);
        assert_eq!(tiny.nodes, before);
    }
}
