//! Morph targets and skins: the shape a viewer shows, not the stored base shape. A mesh's
//! morph targets are applied at the node's (else the mesh's) default weights, and a skinned
//! mesh is posed by its joints' transforms in the node hierarchy as stored (glTF 2.0 §3.7.3
//! and §3.7.4: no animation is played). Baking the base shape or the bind pose instead would
//! put the illuminance on surfaces the viewer does not show.

use glam::{DMat3, DMat4, DVec3, Vec3};

use super::accessor::{check_count, read_floats, Allowed};
use crate::error::PrimitiveProblem;

/// How one placement of a mesh is posed.
#[derive(Clone, Debug)]
pub(super) struct Pose {
    /// The node's world transform; a skinned mesh ignores it (glTF §3.7.3.3: only the joints
    /// place a skinned mesh).
    pub world: DMat4,
    /// Morph target weights (the node's, else the mesh's; missing ones are 0).
    pub weights: Vec<f32>,
    /// Per joint of the node's skin: the joint's world transform times its inverse bind
    /// matrix.
    pub joints: Option<Vec<DMat4>>,
}

/// One morph target's displacements.
#[derive(Debug, Default)]
pub(super) struct Target {
    pub positions: Option<Vec<Vec3>>,
    pub normals: Option<Vec<Vec3>>,
}

/// One JOINTS_n / WEIGHTS_n set: four joint indices and their weights per vertex.
#[derive(Debug)]
pub(super) struct Influences {
    pub joints: Vec<[f32; 4]>,
    pub weights: Vec<[f32; 4]>,
}

/// The morph targets a primitive needs read: none unless some placement gives one a weight.
pub(super) fn read_targets(
    primitive: &gltf::Primitive,
    buffers: &[Vec<u8>],
    count: usize,
) -> Result<Vec<Target>, PrimitiveProblem> {
    let read = |accessor: Option<gltf::Accessor>, semantic: &str, allowed| {
        accessor
            .map(|a| {
                let values = read_floats::<3>(&a, buffers, semantic, allowed)?;
                check_count(&a, semantic, count, values.len())?;
                Ok(values.into_iter().map(Vec3::from).collect())
            })
            .transpose()
    };
    primitive
        .morph_targets()
        .map(|t| {
            Ok(Target {
                // KHR_mesh_quantization allows integer displacements, normalized or not.
                positions: read(t.positions(), "target POSITION", Allowed::AnyQuantized)?,
                normals: read(t.normals(), "target NORMAL", Allowed::SignedNormalized)?,
            })
        })
        .collect()
}

/// Every JOINTS_n / WEIGHTS_n pair of a primitive (n = 0, 1, … while both exist).
pub(super) fn read_influences(
    primitive: &gltf::Primitive,
    buffers: &[Vec<u8>],
    count: usize,
) -> Result<Vec<Influences>, PrimitiveProblem> {
    let mut sets = Vec::new();
    for set in 0.. {
        let (Some(joints), Some(weights)) = (
            primitive.get(&gltf::Semantic::Joints(set)),
            primitive.get(&gltf::Semantic::Weights(set)),
        ) else {
            break;
        };
        // JOINTS_n: unsigned byte or short indices; WEIGHTS_n: float or normalized unsigned.
        let j = read_floats::<4>(
            &joints,
            buffers,
            &format!("JOINTS_{set}"),
            Allowed::AnyQuantized,
        )?;
        let w = read_floats::<4>(
            &weights,
            buffers,
            &format!("WEIGHTS_{set}"),
            Allowed::UnsignedNormalized,
        )?;
        check_count(&joints, &format!("JOINTS_{set}"), count, j.len())?;
        check_count(&weights, &format!("WEIGHTS_{set}"), count, w.len())?;
        sets.push(Influences {
            joints: j,
            weights: w,
        });
    }
    Ok(sets)
}

/// A primitive's positions and normals in world space, posed; `mirrored` where the vertex's
/// transform reverses orientation (the triangle's winding then flips, glTF §3.7.4).
pub(super) struct Posed {
    pub positions: Vec<DVec3>,
    pub normals: Option<Vec<DVec3>>,
    pub mirrored: Vec<bool>,
}

/// Morphs, then skins (or places rigidly), one primitive. A joint index beyond the skin's
/// joints is an error; a vertex whose weights sum to 0 stays where the node places it.
pub(super) fn pose(
    positions: &[Vec3],
    normals: Option<&[Vec3]>,
    targets: &[Target],
    influences: &[Influences],
    pose: &Pose,
) -> Result<Posed, PrimitiveProblem> {
    let mut p: Vec<DVec3> = positions.iter().map(|p| p.as_dvec3()).collect();
    let mut n: Option<Vec<DVec3>> = normals.map(|n| n.iter().map(|n| n.as_dvec3()).collect());
    for (target, &w) in targets.iter().zip(&pose.weights) {
        let w = w as f64;
        if w == 0.0 {
            continue;
        }
        if let Some(d) = &target.positions {
            p.iter_mut()
                .zip(d)
                .for_each(|(p, d)| *p += w * d.as_dvec3());
        }
        if let (Some(n), Some(d)) = (&mut n, &target.normals) {
            n.iter_mut()
                .zip(d)
                .for_each(|(n, d)| *n += w * d.as_dvec3());
        }
    }
    let rigid = |m: DMat4| {
        let linear = DMat3::from_mat4(m);
        let det = linear.determinant();
        (det.abs() > 1e-300)
            .then(|| linear.inverse().transpose())
            .map(|nm| (nm, det < 0.0))
    };
    let matrices: Vec<DMat4> = match (&pose.joints, influences.is_empty()) {
        (Some(joints), false) => (0..p.len())
            .map(|v| {
                let mut m = DMat4::ZERO;
                let mut total = 0.0;
                for set in influences {
                    for k in 0..4 {
                        let w = set.weights[v][k] as f64;
                        if w == 0.0 {
                            continue;
                        }
                        let j = set.joints[v][k] as usize;
                        let joint = joints.get(j).ok_or(PrimitiveProblem::JointOutOfRange {
                            joint: j,
                            joints: joints.len(),
                        })?;
                        m += *joint * w;
                        total += w;
                    }
                }
                // The weights should sum to 1; they are normalized so that quantized ones
                // (a sum of 254/255, say) do not shrink the mesh.
                Ok(if total > 0.0 {
                    m * (1.0 / total)
                } else {
                    pose.world
                })
            })
            .collect::<Result<_, PrimitiveProblem>>()?,
        _ => Vec::new(),
    };
    Ok(if matrices.is_empty() {
        let placement = rigid(pose.world);
        Posed {
            positions: p.iter().map(|p| pose.world.transform_point3(*p)).collect(),
            normals: n.and_then(|n| {
                placement.map(|(m, _)| n.iter().map(|n| (m * *n).normalize_or_zero()).collect())
            }),
            mirrored: vec![placement.is_some_and(|(_, mirror)| mirror); p.len()],
        }
    } else {
        let per_vertex: Vec<_> = matrices.iter().map(|&m| rigid(m)).collect();
        Posed {
            positions: p
                .iter()
                .zip(&matrices)
                .map(|(p, m)| m.transform_point3(*p))
                .collect(),
            normals: n.map(|n| {
                n.iter()
                    .zip(&per_vertex)
                    .map(|(n, m)| m.map_or(DVec3::ZERO, |(m, _)| (m * *n).normalize_or_zero()))
                    .collect()
            }),
            mirrored: per_vertex
                .iter()
                .map(|m| m.is_some_and(|(_, mirror)| mirror))
                .collect(),
        }
    })
}
