//! Checks on a glTF file's JSON before the gltf crate is given it.
//!
//! The gltf crate's validation lets through files that its accessors then `unwrap` or index
//! out of range on (read in gltf 1.4.1's source: `Image::source`, `Camera::projection`,
//! `Light::kind`, the accessor iterators, `Primitive::get`). Each check here stands in front of
//! one of those, and names the place as a JSON path (`images[0]`, `cameras[1]`,
//! `extensions.KHR_lights_punctual.lights[2]`).
//!
//! The node graph is checked here too, in one pass over the nodes (linear time): a cycle is an
//! error, and so is a graph whose spawn count (a node reached from several parents is spawned
//! once per path) or depth passes the limits. Rejected: the importer's old guard, a cap of a
//! million spawns, which let a self-parented node spawn a million entities (2–4 GB) first.

use gltf::json::{self, Root, validation::Checked};

use crate::limits;

/// A failed check: the JSON path and what is wrong there.
pub type Problem = (String, String);

fn problem(place: impl Into<String>, message: impl Into<String>) -> Problem {
    (place.into(), message.into())
}

/// Every pre-check, in the order the importer would meet the problems.
pub fn check_root(root: &Root) -> Result<(), Problem> {
    check_primitive_references(root)?;
    check_strides(root)?;
    check_images(root)?;
    check_cameras(root)?;
    check_lights(root)?;
    check_motion_references(root)?;
    Ok(())
}

/// Every index the motion data holds exists: a node's skin, a skin's joints, skeleton and
/// inverse bind matrices, a morph target's accessors, an animation channel's sampler and
/// node, a sampler's accessors. The importer reads them without looking again.
fn check_motion_references(root: &Root) -> Result<(), Problem> {
    let (accessors, nodes) = (root.accessors.len(), root.nodes.len());
    let past = |place: String, what: &str, index: usize, count: usize| {
        Err(problem(
            place,
            format!("refers to {what} {index}, but the file has {count}"),
        ))
    };
    for (n, node) in root.nodes.iter().enumerate() {
        if let Some(skin) = node.skin
            && skin.value() >= root.skins.len()
        {
            return past(
                format!("nodes[{n}].skin"),
                "skin",
                skin.value(),
                root.skins.len(),
            );
        }
    }
    for (s, skin) in root.skins.iter().enumerate() {
        for (k, joint) in skin.joints.iter().enumerate() {
            if joint.value() >= nodes {
                return past(
                    format!("skins[{s}].joints[{k}]"),
                    "node",
                    joint.value(),
                    nodes,
                );
            }
        }
        if let Some(node) = skin.skeleton
            && node.value() >= nodes
        {
            return past(format!("skins[{s}].skeleton"), "node", node.value(), nodes);
        }
        if let Some(a) = skin.inverse_bind_matrices
            && a.value() >= accessors
        {
            let place = format!("skins[{s}].inverseBindMatrices");
            return past(place, "accessor", a.value(), accessors);
        }
    }
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            for (t, target) in primitive.targets.iter().flatten().enumerate() {
                let named = [
                    ("POSITION", target.positions),
                    ("NORMAL", target.normals),
                    ("TANGENT", target.tangents),
                ];
                for (name, a) in named {
                    if let Some(a) = a
                        && a.value() >= accessors
                    {
                        let place = format!("meshes[{m}].primitives[{p}].targets[{t}].{name}");
                        return past(place, "accessor", a.value(), accessors);
                    }
                }
            }
        }
    }
    for (a, animation) in root.animations.iter().enumerate() {
        for (c, channel) in animation.channels.iter().enumerate() {
            let place = format!("animations[{a}].channels[{c}]");
            if channel.sampler.value() >= animation.samplers.len() {
                let count = animation.samplers.len();
                return past(
                    place + ".sampler",
                    "sampler",
                    channel.sampler.value(),
                    count,
                );
            }
            if channel.target.node.value() >= nodes {
                let node = channel.target.node.value();
                return past(place + ".target.node", "node", node, nodes);
            }
            if channel.target.path == Checked::Invalid {
                return Err(problem(
                    place + ".target.path",
                    "is not a glTF 2.0 property",
                ));
            }
        }
        for (k, sampler) in animation.samplers.iter().enumerate() {
            let place = format!("animations[{a}].samplers[{k}]");
            for (name, index) in [("input", sampler.input), ("output", sampler.output)] {
                if index.value() >= accessors {
                    return past(
                        format!("{place}.{name}"),
                        "accessor",
                        index.value(),
                        accessors,
                    );
                }
            }
            if sampler.interpolation == Checked::Invalid {
                return Err(problem(
                    place + ".interpolation",
                    "is not STEP, LINEAR or CUBICSPLINE",
                ));
            }
        }
    }
    Ok(())
}

/// Every accessor a mesh primitive names exists (the gltf crate's validator would panic).
fn check_primitive_references(root: &Root) -> Result<(), Problem> {
    let count = root.accessors.len();
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let place = format!("meshes[{m}].primitives[{p}]");
            let attributes = primitive.attributes.values().map(|a| a.value());
            for index in attributes.chain(primitive.indices.iter().map(|i| i.value())) {
                if index >= count {
                    return Err(problem(
                        place,
                        format!("refers to accessor {index}, but the file has {count}"),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// A buffer view's byteStride, where an accessor uses it, is at least the accessor's element
/// size (the crate's iterator slices each element out of a stride's worth of bytes, and panics
/// on a stride of 8 for a VEC3 of f32).
fn check_strides(root: &Root) -> Result<(), Problem> {
    for (a, accessor) in root.accessors.iter().enumerate() {
        let (Some(view), Checked::Valid(component), Checked::Valid(kind)) = (
            accessor.buffer_view,
            &accessor.component_type,
            &accessor.type_,
        ) else {
            continue;
        };
        let Some(view_json) = root.buffer_views.get(view.value()) else {
            return Err(problem(
                format!("accessors[{a}]"),
                format!(
                    "refers to bufferViews[{}], but the file has {}",
                    view.value(),
                    root.buffer_views.len()
                ),
            ));
        };
        let element = component.0.size() * kind.multiplicity();
        if let Some(stride) = view_json.byte_stride
            && stride.0 < element
        {
            return Err(problem(
                format!("bufferViews[{}]", view.value()),
                format!(
                    "byteStride {} is smaller than the {element}-byte elements of accessors[{a}] \
                     ({kind:?} of {:?})",
                    stride.0, component.0
                ),
            ));
        }
        if accessor.sparse.is_some() {
            return Err(problem(
                format!("accessors[{a}]"),
                "sparse accessors are not supported",
            ));
        }
    }
    Ok(())
}

/// An image has a `uri` or a `bufferView` (with a `mimeType`), not neither and not both.
fn check_images(root: &Root) -> Result<(), Problem> {
    for (i, image) in root.images.iter().enumerate() {
        let place = format!("images[{i}]");
        match (&image.uri, image.buffer_view) {
            (None, None) => {
                return Err(problem(place, "has neither a uri nor a bufferView"));
            }
            (Some(_), Some(_)) => {
                return Err(problem(place, "has both a uri and a bufferView"));
            }
            (None, Some(view)) => {
                if image.mime_type.is_none() {
                    return Err(problem(place, "has a bufferView but no mimeType"));
                }
                if view.value() >= root.buffer_views.len() {
                    return Err(problem(
                        place,
                        format!(
                            "refers to bufferViews[{}], but the file has {}",
                            view.value(),
                            root.buffer_views.len()
                        ),
                    ));
                }
            }
            (Some(_), None) => {}
        }
    }
    for (t, texture) in root.textures.iter().enumerate() {
        if texture.source.value() >= root.images.len() {
            return Err(problem(
                format!("textures[{t}]"),
                format!(
                    "refers to images[{}], but the file has {}",
                    texture.source.value(),
                    root.images.len()
                ),
            ));
        }
    }
    Ok(())
}

/// A camera's `type` names a member it has.
fn check_cameras(root: &Root) -> Result<(), Problem> {
    use json::camera::Type;
    for (c, camera) in root.cameras.iter().enumerate() {
        let place = format!("cameras[{c}]");
        match camera.type_ {
            Checked::Valid(Type::Perspective) if camera.perspective.is_none() => {
                return Err(problem(
                    place,
                    "type is \"perspective\" but it has no \"perspective\" member",
                ));
            }
            Checked::Valid(Type::Orthographic) if camera.orthographic.is_none() => {
                return Err(problem(
                    place,
                    "type is \"orthographic\" but it has no \"orthographic\" member",
                ));
            }
            Checked::Invalid => return Err(problem(place, "type is not a camera type")),
            _ => {}
        }
    }
    Ok(())
}

/// The place of light `j` in the file.
pub fn light_place(j: usize) -> String {
    format!("extensions.KHR_lights_punctual.lights[{j}]")
}

/// A spot light has its `spot` member; a node's light exists.
fn check_lights(root: &Root) -> Result<(), Problem> {
    use json::extensions::scene::khr_lights_punctual::Type;
    let lights = root
        .extensions
        .as_ref()
        .and_then(|e| e.khr_lights_punctual.as_ref())
        .map_or(&[][..], |l| &l.lights[..]);
    for (j, light) in lights.iter().enumerate() {
        match light.type_ {
            Checked::Valid(Type::Spot) if light.spot.is_none() => {
                return Err(problem(
                    light_place(j),
                    "type is \"spot\" but it has no \"spot\" member",
                ));
            }
            Checked::Invalid => return Err(problem(light_place(j), "type is not a light type")),
            _ => {}
        }
    }
    for (n, node) in root.nodes.iter().enumerate() {
        if let Some(light) = node
            .extensions
            .as_ref()
            .and_then(|e| e.khr_lights_punctual.as_ref())
            && light.light.value() >= lights.len()
        {
            return Err(problem(
                format!("nodes[{n}].extensions.KHR_lights_punctual"),
                format!(
                    "refers to light {}, but the file has {}",
                    light.light.value(),
                    lights.len()
                ),
            ));
        }
    }
    Ok(())
}

/// What spawning a scene's node trees would cost: entities (nodes and their primitives) and
/// the deepest level, found in one pass over the node graph. A cycle is an error naming a node
/// on it; children that do not exist are errors.
pub fn check_node_graph(root: &Root, roots: &[usize]) -> Result<(u64, u64), Problem> {
    let n = root.nodes.len();
    let primitives = |node: usize| -> u64 {
        root.nodes[node]
            .mesh
            .and_then(|m| root.meshes.get(m.value()))
            .map_or(0, |m| m.primitives.len() as u64)
    };
    let children = |node: usize| -> &[json::Index<json::Node>] {
        root.nodes[node].children.as_deref().unwrap_or(&[])
    };
    for (i, node) in root.nodes.iter().enumerate() {
        for c in node.children.iter().flatten() {
            if c.value() >= n {
                return Err(problem(
                    format!("nodes[{i}].children"),
                    format!("refers to nodes[{}], but the file has {n}", c.value()),
                ));
            }
        }
    }
    // Per node: the entities its subtree spawns and its height, computed once (memoised), so
    // a node shared by many parents costs one visit however often it would be spawned.
    const UNSEEN: u8 = 0;
    const OPEN: u8 = 1;
    const DONE: u8 = 2;
    let mut state = vec![UNSEEN; n];
    let mut count = vec![0u64; n];
    let mut height = vec![0u64; n];
    for &start in roots {
        if start >= n {
            return Err(problem(
                "scenes",
                format!("refers to nodes[{start}], but the file has {n}"),
            ));
        }
        if state[start] == DONE {
            continue;
        }
        // An explicit stack of (node, next child to visit).
        let mut stack = vec![(start, 0usize)];
        state[start] = OPEN;
        while let Some(&mut (node, ref mut next)) = stack.last_mut() {
            if let Some(child) = children(node).get(*next) {
                *next += 1;
                let c = child.value();
                match state[c] {
                    OPEN => {
                        return Err(problem(
                            format!("nodes[{node}].children"),
                            format!(
                                "nodes[{c}] is its own ancestor: the node hierarchy has a cycle"
                            ),
                        ));
                    }
                    UNSEEN => {
                        state[c] = OPEN;
                        stack.push((c, 0));
                    }
                    _ => {}
                }
                continue;
            }
            let (sum, deepest) = children(node).iter().fold((0u64, 0u64), |(s, d), c| {
                (s.saturating_add(count[c.value()]), d.max(height[c.value()]))
            });
            count[node] = sum.saturating_add(1 + primitives(node));
            height[node] = deepest + 1;
            state[node] = DONE;
            stack.pop();
        }
    }
    let entities = roots.iter().fold(0u64, |s, &r| s.saturating_add(count[r]));
    let depth = roots.iter().map(|&r| height[r]).max().unwrap_or(0);
    if depth > limits::MAX_HIERARCHY_DEPTH {
        return Err(problem(
            "nodes",
            format!(
                "the node hierarchy is {depth} levels deep; the limit is {}",
                limits::MAX_HIERARCHY_DEPTH
            ),
        ));
    }
    Ok((entities, depth))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn root(nodes: serde_json::Value) -> Root {
        let json = serde_json::json!({"asset": {"version": "2.0"}, "nodes": nodes});
        serde_json::from_value(json).unwrap()
    }

    #[test]
    fn a_shared_node_counts_once_per_path_without_being_walked_per_path() {
        // 60 levels, each node listing the next twice: 2^61 − 1 spawns, 61 visits.
        let mut nodes: Vec<serde_json::Value> = (0..60)
            .map(|i| serde_json::json!({"children": [i + 1, i + 1]}))
            .collect();
        nodes.push(serde_json::json!({}));
        let (entities, depth) = check_node_graph(&root(nodes.into()), &[0]).unwrap();
        assert_eq!(entities, (1u64 << 61) - 1);
        assert_eq!(depth, 61);
    }

    #[test]
    fn cycles_are_found_and_placed() {
        let r = root(serde_json::json!([{"children": [1]}, {"children": [2]}, {"children": [1]}]));
        let (place, message) = check_node_graph(&r, &[0]).unwrap_err();
        assert_eq!(place, "nodes[2].children");
        assert!(
            message.contains("nodes[1] is its own ancestor"),
            "{message}"
        );
        let r = root(serde_json::json!([{"children": [0]}]));
        assert!(check_node_graph(&r, &[0]).is_err());
    }

    #[test]
    fn a_deep_chain_is_measured_without_recursion() {
        let n = 100_000;
        let mut nodes: Vec<serde_json::Value> = (0..n - 1)
            .map(|i| serde_json::json!({"children": [i + 1]}))
            .collect();
        nodes.push(serde_json::json!({}));
        let (_, message) = check_node_graph(&root(nodes.into()), &[0]).unwrap_err();
        assert!(message.contains("100000 levels deep"), "{message}");
    }
}
