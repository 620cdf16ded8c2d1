//! The scene's acceleration structure: the obvhs BVH2 built over the triangles (per preset),
//! flattened into two-child nodes with four-triangle leaf groups in BVH order, and refit in place
//! when the vertices move.

use std::sync::OnceLock;

use glam::{Vec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::bvh2::node::Bvh2Node;
use obvhs::bvh2::{leaf_collapser::collapse, reinsertion::ReinsertionOptimizer, Bvh2};
use obvhs::ploc::PlocBuilder;
use obvhs::BvhBuildParams;

use super::super::traverse::{self, ChildRef, FlatNode, TriangleGroup, TrianglePositions};
use super::Scene;
use crate::avatar::PosedMesh;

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

impl Scene {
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
    pub(super) fn rebuild_bvh(&mut self, preset: BuildPreset) {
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
    /// `Scene::fit_boxes`): far cheaper than a rebuild, with no traversal loss for morphs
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
    pub(super) fn bvh_for_current_pose(&self) -> &Bvh2 {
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::avatar::{Material, Topology};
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
