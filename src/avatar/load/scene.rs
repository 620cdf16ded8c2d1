//! Walking the default scene (or scene 0): world transforms of mesh nodes and perspective cameras.

use glam::{Affine3A, Mat4, Quat, Vec3, Vec4};

use crate::avatar::SceneCamera;

/// A node with a mesh, and its world transform.
pub(super) struct PlacedMesh<'a> {
    pub node: gltf::Node<'a>,
    pub world: Affine3A,
}

/// The scene's mesh nodes in depth-first order, and its perspective cameras.
pub(super) struct SceneContents<'a> {
    pub meshes: Vec<PlacedMesh<'a>>,
    pub cameras: Vec<SceneCamera>,
}

/// A node's local transform, checked finite and affine.
fn local_transform(node: &gltf::Node<'_>) -> Result<Affine3A, String> {
    let label = format!("node {}", node.index());
    match node.transform() {
        gltf::scene::Transform::Matrix { matrix } => {
            let m = Mat4::from_cols_array_2d(&matrix);
            if !m.is_finite() {
                return Err(format!("{label}: matrix is not finite"));
            }
            if m.row(3) != Vec4::W {
                return Err(format!(
                    "{label}: matrix's last row is {:?}, not [0, 0, 0, 1]",
                    m.row(3).to_array()
                ));
            }
            Ok(Affine3A::from_mat4(m))
        }
        gltf::scene::Transform::Decomposed { translation, rotation, scale } => {
            let (t, q, s) = (Vec3::from(translation), Quat::from_array(rotation), Vec3::from(scale));
            if !t.is_finite() || !q.is_finite() || !s.is_finite() {
                return Err(format!("{label}: translation, rotation or scale is not finite"));
            }
            let length = q.length();
            if length < 1e-6 {
                return Err(format!("{label}: rotation quaternion has length {length}"));
            }
            Ok(Affine3A::from_scale_rotation_translation(s, q / length, t))
        }
    }
}

/// Walks the default scene, or scene 0 when there is no default.
pub(super) fn traverse(document: &gltf::Document) -> Result<SceneContents<'_>, String> {
    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .ok_or("the file has no scene, so nothing to show")?;
    let mut seen = vec![false; document.nodes().len()];
    let mut contents = SceneContents { meshes: Vec::new(), cameras: Vec::new() };
    let mut stack: Vec<(gltf::Node<'_>, Affine3A)> =
        scene.nodes().collect::<Vec<_>>().into_iter().rev().map(|n| (n, Affine3A::IDENTITY)).collect();
    while let Some((node, parent)) = stack.pop() {
        if std::mem::replace(&mut seen[node.index()], true) {
            return Err(format!(
                "node {} is reached twice from scene {} (a cycle, or a node with two parents)",
                node.index(),
                scene.index()
            ));
        }
        let world = parent * local_transform(&node)?;
        if let Some(camera) = node.camera() {
            if let gltf::camera::Projection::Perspective(perspective) = camera.projection() {
                let yfov = perspective.yfov();
                if !(yfov.is_finite() && yfov > 0.0 && yfov < std::f32::consts::PI) {
                    return Err(format!("camera {}: yfov {yfov} rad is not in (0, π)", camera.index()));
                }
                let name = camera
                    .name()
                    .or(node.name())
                    .map_or_else(|| format!("camera {}", camera.index()), str::to_owned);
                let world_from_camera = rigid(world)
                    .ok_or_else(|| format!("camera {}: its node's transform is singular", camera.index()))?;
                contents.cameras.push(SceneCamera {
                    name,
                    world_from_camera,
                    vertical_fov_deg: yfov.to_degrees(),
                });
            }
        }
        let children: Vec<_> = node.children().collect();
        if node.mesh().is_some() {
            contents.meshes.push(PlacedMesh { node, world });
        }
        stack.extend(children.into_iter().rev().map(|c| (c, world)));
    }
    Ok(contents)
}

/// A camera node's world transform without its scale: the same position, the same viewing axis
/// (local −Z) and the up axis made orthogonal to it. A camera sees the same through any scale of
/// its node (glTF samples scale whole scenes by 100), but projection and the solver assume a
/// rigid pose. `None` for a singular transform.
fn rigid(world: Affine3A) -> Option<Affine3A> {
    let m = world.matrix3;
    let back = m.z_axis.try_normalize()?;
    let right = m.y_axis.cross(back).try_normalize()?;
    let up = back.cross(right);
    Some(Affine3A::from_mat3_translation(
        glam::Mat3::from_cols(right.into(), up.into(), back.into()),
        world.translation.into(),
    ))
}
