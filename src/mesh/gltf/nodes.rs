//! The node hierarchy: the scene's roots chosen, its nodes walked depth first with their
//! transforms (matrix or TRS) composed down the tree, and an instance added per mesh node.

use ::gltf::json::{self, Value};
use glam::{DMat4, DQuat, DVec3};

use super::{Loader, MAX_DEPTH, MAX_NODE_VISITS};
use crate::Result;
use crate::mesh::scene::SourceNode;

impl Loader<'_> {
    pub(super) fn load_scene(&mut self) -> Result<()> {
        let root = self.root;
        if root.nodes.is_empty() {
            for m in 0..root.meshes.len() {
                self.add_instance(m, DMat4::IDENTITY, None)?;
            }
            return Ok(());
        }
        self.scene_index = match (root.scene, root.scenes.is_empty()) {
            (Some(s), _) => Some(s.value()),
            (None, false) => Some(0),
            (None, true) => None,
        };
        let roots: Vec<usize> = match (root.scene, root.scenes.first()) {
            (Some(s), _) => {
                let scene = root.scenes.get(s.value()).ok_or_else(|| {
                    self.err(format!(
                        "default scene {} does not exist ({} scenes)",
                        s.value(),
                        root.scenes.len()
                    ))
                })?;
                scene.nodes.iter().map(|n| n.value()).collect()
            }
            (None, Some(scene)) => scene.nodes.iter().map(|n| n.value()).collect(),
            (None, None) => {
                let mut is_child = vec![false; root.nodes.len()];
                for node in &root.nodes {
                    for c in node.children.iter().flatten() {
                        if let Some(flag) = is_child.get_mut(c.value()) {
                            *flag = true;
                        }
                    }
                }
                (0..root.nodes.len()).filter(|&i| !is_child[i]).collect()
            }
        };

        let mut stack: Vec<(usize, DMat4, usize, Option<usize>)> = roots
            .iter()
            .rev()
            .map(|&n| (n, DMat4::IDENTITY, 0, None))
            .collect();
        let mut visits = 0usize;
        let mut visited = vec![false; root.nodes.len()];
        while let Some((n, parent, depth, parent_visit)) = stack.pop() {
            visits += 1;
            if visits > MAX_NODE_VISITS {
                return Err(self.err(format!(
                    "node hierarchy expands to more than {MAX_NODE_VISITS} nodes"
                )));
            }
            if depth > MAX_DEPTH {
                return Err(self.err(format!(
                    "node hierarchy is deeper than {MAX_DEPTH} levels (is it cyclic?)"
                )));
            }
            let node = root.nodes.get(n).ok_or_else(|| {
                self.err(format!(
                    "node {n} does not exist ({} nodes)",
                    root.nodes.len()
                ))
            })?;
            if let Some(m) = node.matrix
                && [m[3], m[7], m[11], m[15]] != [0.0, 0.0, 0.0, 1.0]
            {
                // The spec's matrices decompose into translation, rotation and scale; a
                // projective row would be read one way here and another by a writer.
                return Err(self.err(format!(
                    "node {n}: its matrix is not affine (the last row must be 0, 0, 0, 1, \
                     got {}, {}, {}, {})",
                    m[3], m[7], m[11], m[15]
                )));
            }
            let world = parent * local_transform(node);
            let visit = self.nodes.len();
            self.node_revisited |= std::mem::replace(&mut visited[n], true);
            self.nodes.push(SourceNode {
                json: self.node_json(n),
                children: Vec::new(),
                world,
            });
            match parent_visit {
                Some(p) => self.nodes[p].children.push(visit),
                None => self.roots.push(visit),
            }
            if let Some(m) = node.mesh {
                // Skinned meshes are placed by their joints; in the bind pose that is the
                // identity, and the spec says to ignore the node's own transform.
                let t = if node.skin.is_some() {
                    DMat4::IDENTITY
                } else {
                    world
                };
                self.add_instance(m.value(), t, Some(visit))?;
            }
            for c in node.children.iter().flatten().rev() {
                stack.push((c.value(), world, depth + 1, Some(visit)));
            }
        }
        Ok(())
    }

    /// Node `n`'s JSON less what an exporter does not carry over (see [`SourceNode::json`]).
    fn node_json(&self, n: usize) -> serde_json::Map<String, Value> {
        let mut json = self
            .value
            .get("nodes")
            .and_then(|nodes| nodes.get(n))
            .and_then(Value::as_object)
            .cloned()
            .unwrap_or_default();
        for key in [
            "mesh",
            "skin",
            "camera",
            "weights",
            "extensions",
            "children",
        ] {
            json.remove(key);
        }
        // The rotation as it was read (see `local_transform`): unit length, and none for a
        // zero or non-finite one, which glTF forbids.
        if let Some(given) = self.root.nodes.get(n).and_then(|node| node.rotation) {
            match unit_rotation(given.0) {
                Some(q) if q.to_array() != given.0.map(f64::from) => {
                    log::warn!(
                        "{}: node {n}'s rotation {:?} is not a unit quaternion; written as {:?}",
                        self.path.display(),
                        given.0,
                        q.as_quat().to_array()
                    );
                    json.insert("rotation".into(), serde_json::json!(q.as_quat().to_array()));
                }
                Some(_) => {}
                None => {
                    log::warn!(
                        "{}: node {n}'s rotation {:?} has no direction; read and written as none",
                        self.path.display(),
                        given.0
                    );
                    json.remove("rotation");
                }
            }
        }
        json
    }
}

fn local_transform(node: &json::Node) -> DMat4 {
    if let Some(m) = node.matrix {
        return DMat4::from_cols_array(&m.map(f64::from));
    }
    let t = DVec3::from_array(node.translation.unwrap_or([0.0; 3]).map(f64::from));
    let s = DVec3::from_array(node.scale.unwrap_or([1.0; 3]).map(f64::from));
    let r = node
        .rotation
        .and_then(|q| unit_rotation(q.0))
        .unwrap_or(DQuat::IDENTITY);
    DMat4::from_scale_rotation_translation(s, r, t)
}

/// A rotation quaternion at unit length, `None` for a zero or non-finite one. One of unit
/// length within the validator's tolerance (and f32 rounding) is kept as given.
fn unit_rotation(q: [f32; 4]) -> Option<DQuat> {
    let q = DQuat::from_array(q.map(f64::from));
    let length = q.length();
    if !q.is_finite() || length == 0.0 {
        return None;
    }
    Some(if (length - 1.0).abs() <= 1e-6 {
        q
    } else {
        q / length
    })
}
