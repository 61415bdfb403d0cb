//! What a glTF file says about motion: animation clips (every channel path and
//! interpolation), skins (joints and inverse bind matrices) and the per-vertex data that
//! deforms a mesh (`JOINTS_n`/`WEIGHTS_n` for n = 0, 1, morph targets' position and normal
//! deltas).
//!
//! Accessors are decoded here from their checked bytes rather than through the gltf crate's
//! readers, which `unreachable!` on component types the JSON may still name (JOINTS_0 as
//! floats, say). Integer outputs of rotations and weights are normalised as the spec says.

use glam::{DAffine3, DMat4, Vec3};
use gltf::accessor::{DataType, Dimensions};

use super::source::{Source, invalid};
use crate::assets::AssetError;
use crate::limits;
use crate::scene::{
    AnimationClip, Channel, DeformData, Interpolation, MAX_INFLUENCES, Property, Sampler,
};

impl Source {
    /// An accessor's elements, `dims` numbers each, as f32: floats as they are, integers as
    /// the spec normalises them (`c / 255` for an unsigned byte, `max(c / 127, −1)` for a
    /// signed one, likewise for shorts). The accessor is checked against its view first.
    pub(super) fn read_numbers(
        &self,
        accessor: &gltf::Accessor,
        place: &str,
        dims: Dimensions,
        types: &[DataType],
    ) -> Result<Vec<f32>, AssetError> {
        self.expect_type(accessor, place, dims, types)?;
        Ok(self.components(accessor, |bytes, kind| match kind {
            DataType::F32 => f32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]),
            DataType::U8 => bytes[0] as f32 / 255.0,
            DataType::I8 => (bytes[0] as i8 as f32 / 127.0).max(-1.0),
            DataType::U16 => u16::from_le_bytes([bytes[0], bytes[1]]) as f32 / 65535.0,
            DataType::I16 => (i16::from_le_bytes([bytes[0], bytes[1]]) as f32 / 32767.0).max(-1.0),
            DataType::U32 => u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as f32,
        }))
    }

    /// An accessor's unsigned integer elements (joint indices).
    fn read_integers(
        &self,
        accessor: &gltf::Accessor,
        place: &str,
        dims: Dimensions,
    ) -> Result<Vec<u32>, AssetError> {
        self.expect_type(accessor, place, dims, &[DataType::U8, DataType::U16])?;
        Ok(self.components(accessor, |bytes, kind| match kind {
            DataType::U8 => bytes[0] as u32,
            _ => u16::from_le_bytes([bytes[0], bytes[1]]) as u32,
        }))
    }

    /// Every component of a checked accessor, decoded by `decode` (given its bytes and type).
    fn components<T>(
        &self,
        accessor: &gltf::Accessor,
        decode: impl Fn(&[u8], DataType) -> T,
    ) -> Vec<T> {
        let view = accessor.view().expect("a checked accessor has a view");
        let buffer = &self.buffers[view.buffer().index()];
        let kind = accessor.data_type();
        let size = kind.size();
        let per_element = accessor.dimensions().multiplicity();
        let stride = view.stride().unwrap_or(accessor.size());
        let base = view.offset() + accessor.offset();
        let mut out = Vec::with_capacity(accessor.count() * per_element);
        for i in 0..accessor.count() {
            for j in 0..per_element {
                let at = base + i * stride + j * size;
                out.push(decode(&buffer[at..at + size], kind));
            }
        }
        out
    }

    /// The clips of the file, each channel's target slot the node's index.
    pub(super) fn clips(
        &self,
        warnings: &mut Vec<String>,
    ) -> Result<Vec<AnimationClip>, AssetError> {
        let keyframes: u64 = self
            .document
            .animations()
            .flat_map(|a| {
                a.channels()
                    .map(|c| c.sampler().input().count() as u64)
                    .collect::<Vec<_>>()
            })
            .sum();
        if keyframes > limits::MAX_KEYFRAMES_PER_FILE {
            return Err(invalid(
                &self.file,
                "animations",
                format!(
                    "its channels hold {keyframes} keyframes; the limit per file is {}",
                    limits::MAX_KEYFRAMES_PER_FILE
                ),
            ));
        }
        let mut clips = Vec::new();
        for animation in self.document.animations() {
            let mut channels = Vec::new();
            for channel in animation.channels() {
                let place = format!(
                    "animations[{}].channels[{}]",
                    animation.index(),
                    channel.index()
                );
                channels.push(self.channel(&channel, &place)?);
            }
            if channels.is_empty() {
                warnings.push(format!("animations[{}] has no channels", animation.index()));
            }
            let name = animation.name().map_or_else(
                || format!("animation {}", animation.index()),
                str::to_string,
            );
            clips.push(AnimationClip::new(name, channels));
        }
        Ok(clips)
    }

    fn channel(
        &self,
        channel: &gltf::animation::Channel,
        place: &str,
    ) -> Result<Channel, AssetError> {
        use gltf::animation::{Interpolation as I, Property as P};
        let sampler = channel.sampler();
        let sampler_place = format!(
            "{place} (animations[{}].samplers[{}])",
            channel.animation().index(),
            sampler.index()
        );
        let input = sampler.input();
        let times = self.read_numbers(
            &input,
            &format!("{sampler_place} input"),
            Dimensions::Scalar,
            &[DataType::F32],
        )?;
        let node = channel.target().node();
        let (property, dims, types): (Property, Dimensions, &[DataType]) =
            match channel.target().property() {
                P::Translation => (Property::Translation, Dimensions::Vec3, &[DataType::F32]),
                P::Scale => (Property::Scale, Dimensions::Vec3, &[DataType::F32]),
                P::Rotation => (
                    Property::Rotation,
                    Dimensions::Vec4,
                    &[
                        DataType::F32,
                        DataType::I8,
                        DataType::U8,
                        DataType::I16,
                        DataType::U16,
                    ],
                ),
                P::MorphTargetWeights => (
                    Property::Weights,
                    Dimensions::Scalar,
                    &[
                        DataType::F32,
                        DataType::I8,
                        DataType::U8,
                        DataType::I16,
                        DataType::U16,
                    ],
                ),
            };
        let interpolation = match sampler.interpolation() {
            I::Step => Interpolation::Step,
            I::Linear => Interpolation::Linear,
            I::CubicSpline => Interpolation::CubicSpline,
        };
        let width = match property {
            Property::Translation | Property::Scale => 3,
            Property::Rotation => 4,
            Property::Weights => {
                let targets = node
                    .mesh()
                    .and_then(|m| m.primitives().map(|p| p.morph_targets().len()).max())
                    .unwrap_or(0);
                if targets == 0 {
                    return Err(invalid(
                        &self.file,
                        format!("{place}.target"),
                        format!(
                            "animates the morph weights of nodes[{}], whose mesh has no morph targets",
                            node.index()
                        ),
                    ));
                }
                targets
            }
        };
        // The output's size checked against the keys before it is read: a file may declare
        // an output as long as its buffers, far past what its keys need.
        let output = sampler.output();
        let numbers = output
            .count()
            .saturating_mul(output.dimensions().multiplicity());
        Sampler::check_counts(interpolation, input.count(), numbers, width)
            .map_err(|e| invalid(&self.file, &sampler_place, e))?;
        let values = self.read_numbers(&output, &format!("{sampler_place} output"), dims, types)?;
        let sampler = Sampler::new(interpolation, times, values, width)
            .map_err(|e| invalid(&self.file, &sampler_place, e))?;
        Ok(Channel {
            target: node.index(),
            property,
            sampler,
        })
    }

    /// A skin's joints (node indices) and inverse bind matrices (identity where the file
    /// gives none), checked: within the joint limit, one matrix per joint, each affine and
    /// finite.
    pub(super) fn skin(
        &self,
        skin: &gltf::Skin,
    ) -> Result<(Vec<usize>, Vec<DAffine3>), AssetError> {
        let place = format!("skins[{}]", skin.index());
        let joints: Vec<usize> = skin.joints().map(|j| j.index()).collect();
        if joints.is_empty() || joints.len() > limits::MAX_JOINTS_PER_SKIN {
            return Err(invalid(
                &self.file,
                format!("{place}.joints"),
                format!(
                    "has {} joints; a skin has 1 to {}",
                    joints.len(),
                    limits::MAX_JOINTS_PER_SKIN
                ),
            ));
        }
        let Some(accessor) = skin.inverse_bind_matrices() else {
            return Ok((joints.clone(), vec![DAffine3::IDENTITY; joints.len()]));
        };
        let ibm_place = format!("{place}.inverseBindMatrices");
        if accessor.count() != joints.len() {
            return Err(invalid(
                &self.file,
                format!("{ibm_place} (accessors[{}])", accessor.index()),
                format!(
                    "holds {} matrices for {} joints: one per joint",
                    accessor.count(),
                    joints.len()
                ),
            ));
        }
        let numbers =
            self.read_numbers(&accessor, &ibm_place, Dimensions::Mat4, &[DataType::F32])?;
        let mut matrices = Vec::with_capacity(joints.len());
        for (k, m) in numbers.chunks_exact(16).enumerate() {
            let m = DMat4::from_cols_array(&std::array::from_fn(|i| m[i] as f64));
            let row = m.row(3);
            let affine = (row - glam::DVec4::W).abs().max_element() < 1e-6;
            if !m.is_finite() || !affine || m.determinant() == 0.0 {
                return Err(invalid(
                    &self.file,
                    format!("{ibm_place} (accessors[{}])", accessor.index()),
                    format!("matrix {k} is not a finite, invertible affine matrix"),
                ));
            }
            matrices.push(DAffine3::from_mat4(m));
        }
        Ok((joints, matrices))
    }

    /// The skin and morph data of a primitive of `mesh` with `vertices` vertices: its joints and
    /// weights (with `joint_count` joints in its node's skin; `None` ignores them), its morph
    /// targets with the mesh's default weights.
    /// `None` when it has neither.
    pub(super) fn deform_data(
        &self,
        mesh: &gltf::Mesh,
        primitive: &gltf::Primitive,
        place: &str,
        vertices: usize,
        joint_count: Option<usize>,
        warnings: &mut Vec<String>,
    ) -> Result<Option<DeformData>, AssetError> {
        let mut data = DeformData::default();
        if let Some(joint_count) = joint_count {
            self.read_influences(primitive, place, vertices, joint_count, &mut data, warnings)?;
        }
        let targets: Vec<_> = primitive.morph_targets().collect();
        if targets.len() > limits::MAX_MORPH_TARGETS
            || (targets.len() as u64).saturating_mul(vertices as u64)
                > limits::MAX_MORPH_TARGET_VERTICES
        {
            return Err(invalid(
                &self.file,
                format!("{place}.targets"),
                format!(
                    "{} morph targets of {vertices} vertices; the limits are {} targets and {} \
                     target vertices per primitive",
                    targets.len(),
                    limits::MAX_MORPH_TARGETS,
                    limits::MAX_MORPH_TARGET_VERTICES
                ),
            ));
        }
        for (t, target) in targets.iter().enumerate() {
            let target_place = format!("{place}.targets[{t}]");
            let read =
                |accessor: Option<gltf::Accessor>, name: &str| -> Result<Vec<Vec3>, AssetError> {
                    let Some(accessor) = accessor else {
                        return Ok(Vec::new());
                    };
                    let here = format!("{target_place}.{name}");
                    if accessor.count() != vertices {
                        return Err(invalid(
                            &self.file,
                            format!("{here} (accessors[{}])", accessor.index()),
                            format!("holds {} deltas for {vertices} vertices", accessor.count()),
                        ));
                    }
                    let numbers =
                        self.read_numbers(&accessor, &here, Dimensions::Vec3, &[DataType::F32])?;
                    if let Some(i) = numbers.iter().position(|v| !v.is_finite()) {
                        return Err(invalid(
                            &self.file,
                            here,
                            format!("delta {} is not finite", i / 3),
                        ));
                    }
                    Ok(numbers
                        .chunks_exact(3)
                        .map(|c| Vec3::new(c[0], c[1], c[2]))
                        .collect())
                };
            let positions = read(target.positions(), "POSITION")?;
            data.morph_positions.push(if positions.is_empty() {
                vec![Vec3::ZERO; vertices]
            } else {
                positions
            });
            data.morph_normals.push(read(target.normals(), "NORMAL")?);
            if target.tangents().is_some() {
                warnings.push(format!("{target_place}.TANGENT: tangent deltas are not used (the engine has no normal maps)"));
            }
        }
        let unplayed = if targets.is_empty() {
            Vec::new()
        } else {
            self.unplayed_target_attributes(mesh.index(), primitive.index())
        };
        for (t, name) in unplayed {
            warnings.push(format!("{place}.targets[{t}].{name}: morph targets of {name} are not played and were ignored"));
        }
        let default_weights = mesh.weights().unwrap_or(&[]);
        if !targets.is_empty() {
            data.default_weights = (0..targets.len())
                .map(|t| default_weights.get(t).copied().unwrap_or(0.0))
                .collect();
        }
        if data.joints.is_empty() && data.morph_positions.is_empty() {
            return Ok(None);
        }
        Ok(Some(data))
    }

    /// Morph target attributes other than POSITION, NORMAL and TANGENT (texture coordinates,
    /// colours), which the gltf crate does not read: found in the JSON as written.
    fn unplayed_target_attributes(&self, mesh: usize, primitive: usize) -> Vec<(usize, String)> {
        let Some(json) = self.json_value() else {
            return Vec::new();
        };
        let targets = json["meshes"][mesh]["primitives"][primitive]["targets"]
            .as_array()
            .cloned()
            .unwrap_or_default();
        let mut out = Vec::new();
        for (t, target) in targets.iter().enumerate() {
            for key in target
                .as_object()
                .map(|o| o.keys().cloned().collect::<Vec<_>>())
                .unwrap_or_default()
            {
                if !["POSITION", "NORMAL", "TANGENT"].contains(&key.as_str()) {
                    out.push((t, key));
                }
            }
        }
        out
    }

    /// JOINTS_0/WEIGHTS_0 and JOINTS_1/WEIGHTS_1 into `data`: each joint index within the
    /// skin, each weight ≥ 0 and finite, each vertex's weights summing to more than 0 and
    /// normalised to sum to 1 (noted when they were off by more than 10⁻³).
    fn read_influences(
        &self,
        primitive: &gltf::Primitive,
        place: &str,
        vertices: usize,
        joint_count: usize,
        data: &mut DeformData,
        warnings: &mut Vec<String>,
    ) -> Result<(), AssetError> {
        data.joints = vec![[0; MAX_INFLUENCES]; vertices];
        data.weights = vec![[0.0; MAX_INFLUENCES]; vertices];
        let mut any = false;
        for set in 0..2u32 {
            let (joints, weights) = (
                primitive.get(&gltf::Semantic::Joints(set)),
                primitive.get(&gltf::Semantic::Weights(set)),
            );
            let (joints, weights) = match (joints, weights) {
                (None, None) => continue,
                (Some(j), Some(w)) => (j, w),
                _ => {
                    return Err(invalid(
                        &self.file,
                        place,
                        format!(
                            "has only one of JOINTS_{set} and WEIGHTS_{set}: they come in pairs"
                        ),
                    ));
                }
            };
            for (accessor, name) in [(&joints, "JOINTS"), (&weights, "WEIGHTS")] {
                if accessor.count() != vertices {
                    return Err(invalid(
                        &self.file,
                        format!("{place} {name}_{set} (accessors[{}])", accessor.index()),
                        format!(
                            "holds {} elements for {vertices} vertices",
                            accessor.count()
                        ),
                    ));
                }
            }
            let j =
                self.read_integers(&joints, &format!("{place} JOINTS_{set}"), Dimensions::Vec4)?;
            let w = self.read_numbers(
                &weights,
                &format!("{place} WEIGHTS_{set}"),
                Dimensions::Vec4,
                &[DataType::F32, DataType::U8, DataType::U16],
            )?;
            let base = 4 * set as usize;
            for v in 0..vertices {
                for k in 0..4 {
                    let (joint, weight) = (j[4 * v + k], w[4 * v + k]);
                    if !(weight.is_finite() && weight >= 0.0) {
                        return Err(invalid(
                            &self.file,
                            format!("{place} WEIGHTS_{set} (accessors[{}])", weights.index()),
                            format!(
                                "vertex {v} has weight {weight}: weights must be finite and ≥ 0"
                            ),
                        ));
                    }
                    if weight > 0.0 && joint as usize >= joint_count {
                        return Err(invalid(
                            &self.file,
                            format!("{place} JOINTS_{set} (accessors[{}])", joints.index()),
                            format!(
                                "vertex {v} names joint {joint}, but its skin has {joint_count}"
                            ),
                        ));
                    }
                    data.joints[v][base + k] = joint.min(u16::MAX as u32) as u16;
                    data.weights[v][base + k] = weight;
                }
            }
            any = true;
        }
        if !any {
            warnings.push(format!(
                "{place}: its node has a skin but it has no JOINTS_0/WEIGHTS_0: drawn unskinned"
            ));
            data.joints.clear();
            data.weights.clear();
            return Ok(());
        }
        let mut renormalised = 0;
        for (v, weights) in data.weights.iter_mut().enumerate() {
            let sum: f64 = weights.iter().map(|&w| w as f64).sum();
            if sum <= 0.0 {
                return Err(invalid(
                    &self.file,
                    format!("{place} WEIGHTS_0"),
                    format!("vertex {v}'s weights sum to 0: a skinned vertex needs a joint"),
                ));
            }
            if (sum - 1.0).abs() > 1e-3 {
                renormalised += 1;
            }
            for w in weights.iter_mut() {
                *w = (*w as f64 / sum) as f32;
            }
        }
        if renormalised > 0 {
            warnings.push(format!(
                "{place}: {renormalised} vertices' weights did not sum to 1 and were normalised"
            ));
        }
        Ok(())
    }
}
