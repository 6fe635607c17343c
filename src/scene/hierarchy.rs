//! The node hierarchy: node transforms composed in `f64` from the JSON numbers, the (mesh,
//! pose) placements of the scene to load with EXT_mesh_gpu_instancing's instances and each
//! skin's joint matrices, and the cameras the nodes place.

use std::path::Path;

use glam::{DMat4, DQuat, DVec3};

use super::accessor::{read_floats, read_matrices, Allowed};
use super::pose::Pose;
use super::Camera;
use crate::error::LoadError;

/// Node-local matrices, read from the JSON text in `f64`: `gltf-json` parses transforms as `f32`,
/// which would move a node at 6·10⁶ m by up to 25 cm.
pub(super) fn node_transforms(
    path: &Path,
    json: &serde_json::Value,
    count: usize,
) -> Result<Vec<DMat4>, LoadError> {
    let nodes = json.get("nodes").and_then(|n| n.as_array());
    (0..count)
        .map(|i| {
            let node = nodes.and_then(|n| n.get(i));
            let numbers = |key: &str| -> Option<Vec<f64>> {
                let values = node?.get(key)?.as_array()?;
                values.iter().map(|v| v.as_f64()).collect()
            };
            let invalid = |reason| LoadError::NodeTransform {
                path: path.to_path_buf(),
                node: i,
                reason,
            };
            let matrix = if let Some(m) = numbers("matrix") {
                let m: [f64; 16] = m
                    .try_into()
                    .map_err(|_| invalid("matrix needs 16 numbers"))?;
                DMat4::from_cols_array(&m)
            } else {
                let t = numbers("translation").unwrap_or(vec![0.0; 3]);
                let r = numbers("rotation").unwrap_or(vec![0.0, 0.0, 0.0, 1.0]);
                let s = numbers("scale").unwrap_or(vec![1.0; 3]);
                if t.len() != 3 || r.len() != 4 || s.len() != 3 {
                    return Err(invalid(
                        "translation, rotation or scale has the wrong length",
                    ));
                }
                let q = DQuat::from_xyzw(r[0], r[1], r[2], r[3]);
                if q.length().is_nan() || q.length() <= 0.0 {
                    return Err(invalid("rotation quaternion has zero length"));
                }
                DMat4::from_scale_rotation_translation(
                    DVec3::from_slice(&s),
                    q.normalize(),
                    DVec3::from_slice(&t),
                )
            };
            if !matrix.is_finite() {
                return Err(invalid("non-finite numbers"));
            }
            Ok(matrix)
        })
        .collect()
}

/// Every (mesh, world matrix) placement of the scene to load: the default scene, else the first,
/// else (a file without scenes) every root node; and the perspective cameras its nodes place.
#[allow(clippy::type_complexity)]
pub(super) fn placements<'a>(
    path: &Path,
    document: &'a gltf::Document,
    transforms: &[DMat4],
    buffers: &[Vec<u8>],
) -> Result<(Vec<(gltf::Mesh<'a>, Pose)>, Vec<Camera>), LoadError> {
    let roots: Vec<gltf::Node> = match document.default_scene().or(document.scenes().next()) {
        Some(scene) => scene.nodes().collect(),
        None => {
            let mut is_child = vec![false; document.nodes().len()];
            for node in document.nodes() {
                node.children().for_each(|c| is_child[c.index()] = true);
            }
            document.nodes().filter(|n| !is_child[n.index()]).collect()
        }
    };
    let mut out = Vec::new();
    let mut cameras = Vec::new();
    // Depth first in file order: a stack pops last-first, so nodes go on it reversed.
    let mut stack: Vec<(gltf::Node, DMat4, usize)> = roots
        .into_iter()
        .rev()
        .map(|n| (n, DMat4::IDENTITY, 0))
        .collect();
    while let Some((node, parent, depth)) = stack.pop() {
        if depth > transforms.len() {
            return Err(LoadError::NodeTransform {
                path: path.to_path_buf(),
                node: node.index(),
                reason: "the node hierarchy has a cycle",
            });
        }
        let world = parent * transforms[node.index()];
        if let Some(mesh) = node.mesh() {
            let weights = (node.weights().or(mesh.weights()))
                .map(<[f32]>::to_vec)
                .unwrap_or_default();
            let joints = node
                .skin()
                .map(|skin| joint_matrices(path, document, transforms, &skin, buffers))
                .transpose()?;
            let pose = |world| Pose {
                world,
                weights: weights.clone(),
                joints: joints.clone(),
            };
            match instances(path, document, &node, buffers)? {
                None => out.push((mesh, pose(world))),
                Some(_) if joints.is_some() => {
                    return Err(LoadError::NodeTransform {
                        path: path.to_path_buf(),
                        node: node.index(),
                        reason: "a skinned mesh cannot also be instanced (EXT_mesh_gpu_instancing)",
                    })
                }
                Some(each) => out.extend(each.into_iter().map(|m| (mesh.clone(), pose(world * m)))),
            }
        }
        if let Some(camera) = node.camera().and_then(|c| placed_camera(&c, &node, world)) {
            cameras.push(camera);
        }
        let children: Vec<gltf::Node> = node.children().collect();
        for child in children.into_iter().rev() {
            stack.push((child, world, depth + 1));
        }
    }
    Ok((out, cameras))
}

/// A skin's joint matrices: each joint node's world transform (its ancestors' transforms as
/// stored, whichever scene holds it) times its inverse bind matrix (identity without the
/// accessor).
fn joint_matrices(
    path: &Path,
    document: &gltf::Document,
    transforms: &[DMat4],
    skin: &gltf::Skin,
    buffers: &[Vec<u8>],
) -> Result<Vec<DMat4>, LoadError> {
    let failure = |reason| LoadError::NodeTransform {
        path: path.to_path_buf(),
        node: skin.joints().next().map_or(0, |j| j.index()),
        reason,
    };
    let mut parent = vec![None; transforms.len()];
    for node in document.nodes() {
        node.children()
            .for_each(|c| parent[c.index()] = Some(node.index()));
    }
    let world = |mut node: usize| -> Result<DMat4, LoadError> {
        let mut m = transforms[node];
        for _ in 0..transforms.len() {
            match parent[node] {
                Some(p) => {
                    m = transforms[p] * m;
                    node = p;
                }
                None => return Ok(m),
            }
        }
        Err(failure("the node hierarchy has a cycle"))
    };
    let inverse_bind = skin
        .inverse_bind_matrices()
        .map(|a| read_matrices(&a, buffers, "inverseBindMatrices"))
        .transpose()
        .map_err(|_| failure("a skin's inverseBindMatrices cannot be read as FLOAT MAT4"))?;
    if inverse_bind
        .as_ref()
        .is_some_and(|m| m.len() < skin.joints().len())
    {
        return Err(failure("a skin has fewer inverseBindMatrices than joints"));
    }
    skin.joints()
        .enumerate()
        .map(|(k, joint)| {
            let bind = inverse_bind.as_ref().map_or(DMat4::IDENTITY, |m| {
                DMat4::from_cols_array_2d(&m[k].map(|c| c.map(f64::from)))
            });
            Ok(world(joint.index())? * bind)
        })
        .collect()
}

/// EXT_mesh_gpu_instancing: a node's instance transforms (TRANSLATION · ROTATION · SCALE from
/// its attributes, each defaulting to the identity), applied before the node's world
/// transform; `None` for a node without the extension.
fn instances(
    path: &Path,
    document: &gltf::Document,
    node: &gltf::Node,
    buffers: &[Vec<u8>],
) -> Result<Option<Vec<DMat4>>, LoadError> {
    let Some(extension) = node.extension_value("EXT_mesh_gpu_instancing") else {
        return Ok(None);
    };
    let failure = |reason| LoadError::NodeTransform {
        path: path.to_path_buf(),
        node: node.index(),
        reason,
    };
    let attributes = extension.get("attributes").and_then(|a| a.as_object());
    let accessor = |name: &str| -> Result<Option<gltf::Accessor>, LoadError> {
        let Some(index) = attributes.and_then(|a| a.get(name)) else {
            return Ok(None);
        };
        let index = index.as_u64().map(|i| i as usize);
        (index.and_then(|i| document.accessors().nth(i)))
            .map(Some)
            .ok_or(failure(
                "an EXT_mesh_gpu_instancing attribute names no accessor",
            ))
    };
    let read = |name: &str, allowed| -> Result<Option<Vec<[f32; 3]>>, LoadError> {
        accessor(name)?
            .map(|a| read_floats::<3>(&a, buffers, name, allowed))
            .transpose()
            .map_err(|_| failure("an EXT_mesh_gpu_instancing accessor cannot be read as VEC3"))
    };
    let translation = read("TRANSLATION", Allowed::AnyQuantized)?;
    let scale = read("SCALE", Allowed::AnyQuantized)?;
    let rotation = accessor("ROTATION")?
        .map(|a| read_floats::<4>(&a, buffers, "ROTATION", Allowed::SignedNormalized))
        .transpose()
        .map_err(|_| failure("the EXT_mesh_gpu_instancing ROTATION cannot be read as VEC4"))?;
    let counts: Vec<usize> = [
        translation.as_ref().map(Vec::len),
        scale.as_ref().map(Vec::len),
        rotation.as_ref().map(Vec::len),
    ]
    .into_iter()
    .flatten()
    .collect();
    let Some(&count) = counts.first() else {
        return Err(failure("its EXT_mesh_gpu_instancing has no attributes"));
    };
    if counts.iter().any(|&c| c != count) {
        return Err(failure(
            "its EXT_mesh_gpu_instancing attributes hold different numbers of instances",
        ));
    }
    let matrices = (0..count)
        .map(|i| {
            let t = translation
                .as_ref()
                .map_or(DVec3::ZERO, |v| DVec3::from(v[i].map(f64::from)));
            let s = scale
                .as_ref()
                .map_or(DVec3::ONE, |v| DVec3::from(v[i].map(f64::from)));
            let r = rotation.as_ref().map_or(DQuat::IDENTITY, |v| {
                let [x, y, z, w] = v[i].map(f64::from);
                DQuat::from_xyzw(x, y, z, w).normalize()
            });
            DMat4::from_scale_rotation_translation(s, r, t)
        })
        .collect();
    Ok(Some(matrices))
}

/// A perspective camera at its node's world placement; none for an orthographic camera, or a
/// placement that is not finite or not invertible (nothing to look through).
fn placed_camera(camera: &gltf::Camera, node: &gltf::Node, world: DMat4) -> Option<Camera> {
    let gltf::camera::Projection::Perspective(perspective) = camera.projection() else {
        return None;
    };
    let (scale, rotation, position) = world.to_scale_rotation_translation();
    let yfov = perspective.yfov() as f64;
    let usable = position.is_finite()
        && rotation.is_finite()
        && scale.min_element().abs() > 0.0
        && yfov > 0.0
        && yfov < std::f64::consts::PI;
    usable.then(|| Camera {
        name: camera.name().or(node.name()).map(str::to_string),
        position,
        rotation: rotation.normalize(),
        yfov,
    })
}
