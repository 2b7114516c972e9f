//! Which leaves of a tree read the simulator's ground truth, found from the tree alone (`tuck validate`
//! builds no node). The paths are the executor's (`Executor::ground_truth_nodes` gives the same list for a
//! built tree; a test holds them equal).

use super::{Control, NodeSpec, NodeSpecKind, TreeFile};
use crate::registry::Registry;
use std::collections::BTreeSet;

/// Paths of the leaves that read ground truth (declared by the node or by a model it names), in tree
/// order; each subtree is followed where it is used, as the executor lowers it.
pub fn ground_truth_nodes(tree: &TreeFile, registry: &Registry) -> Vec<String> {
    let mut out = Vec::new();
    if let Some(root) = tree.trees.get(&tree.main) {
        walk(
            tree,
            registry,
            root,
            &tree.main,
            &mut BTreeSet::new(),
            &mut out,
        );
    }
    out
}

fn name(spec: &NodeSpec) -> String {
    match &spec.kind {
        NodeSpecKind::Leaf(l) => l.name.clone(),
        NodeSpecKind::Control(c, _) => c.name().to_string(),
        NodeSpecKind::SubTree { .. } => "SubTree".to_string(),
    }
}

fn walk(
    tree: &TreeFile,
    registry: &Registry,
    spec: &NodeSpec,
    path: &str,
    // Subtrees on the current path: the loader refuses recursion, this only keeps a bad tree finite.
    open: &mut BTreeSet<String>,
    out: &mut Vec<String>,
) {
    match &spec.kind {
        NodeSpecKind::Leaf(leaf) => {
            if registry
                .manifest(&leaf.name)
                .is_some_and(|m| registry.node_reads_ground_truth(m, &leaf.params))
            {
                out.push(path.to_string());
            }
        }
        NodeSpecKind::SubTree { id, .. } => {
            if let Some(sub) = tree.trees.get(id) {
                if open.insert(id.clone()) {
                    walk(tree, registry, sub, &format!("{path}:{id}"), open, out);
                    open.remove(id);
                }
            }
        }
        NodeSpecKind::Control(control, children) => {
            // The executor's labels: Sequence and Fallback always index their children; the decorators
            // never do; the rest index unless there is one child (reactive and parallel nodes always).
            let indexed = match control {
                Control::Sequence | Control::Fallback => true,
                Control::Inverter | Control::ForceSuccess | Control::ForceFailure => false,
                Control::ReactiveSequence
                | Control::ReactiveFallback
                | Control::Parallel { .. } => true,
                _ => children.len() != 1,
            };
            for (i, c) in children.iter().enumerate() {
                let child = if indexed {
                    format!("{path}/{}[{i}]", name(c))
                } else {
                    format!("{path}/{}", name(c))
                };
                walk(tree, registry, c, &child, open, out);
            }
        }
    }
}
