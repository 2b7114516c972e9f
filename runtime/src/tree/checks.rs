//! Checks of a whole tree file once each node passed its own: no recursive or too-deep subtrees, no remap of a
//! key the subtree does not use, and every blackboard key read with a type its writers write and with a
//! writer at all.

use super::args::list;
use super::load::place_from;
use super::validate::Fail;
use super::{Binding, NodeSpec, NodeSpecKind};
use crate::registry::Registry;
use crate::tree::syntax::Pos;
use std::collections::{BTreeMap, BTreeSet};
use tuck_api::{Ty, Value};

/// Nodes from the root of a tree to its deepest leaf, subtrees included, are capped so that executing a
/// tree (which recurses over it) cannot exhaust the stack however the file is written.
const MAX_TREE_DEPTH: usize = 256;

/// Every SubTree reference in `node` with its nesting depth; returns the tree's own depth.
fn subtree_refs<'a>(
    node: &'a NodeSpec,
    depth: usize,
    out: &mut Vec<(&'a str, Pos, usize)>,
) -> usize {
    match &node.kind {
        NodeSpecKind::Control(_, children) => children
            .iter()
            .map(|c| subtree_refs(c, depth + 1, out))
            .max()
            .unwrap_or(depth),
        NodeSpecKind::SubTree { id, .. } => {
            out.push((id, node.pos, depth));
            depth
        }
        NodeSpecKind::Leaf(_) => depth,
    }
}

/// Refuses recursive subtrees and trees nested deeper than [`MAX_TREE_DEPTH`].
pub(super) fn check_recursion(trees: &BTreeMap<String, NodeSpec>) -> Result<(), Fail> {
    /// Returns the depth of `name` with its subtrees expanded.
    fn visit<'a>(
        name: &'a str,
        trees: &'a BTreeMap<String, NodeSpec>,
        stack: &mut Vec<&'a str>,
        depths: &mut BTreeMap<&'a str, usize>,
    ) -> Result<usize, Fail> {
        if let Some(&d) = depths.get(name) {
            return Ok(d);
        }
        stack.push(name);
        let mut refs = Vec::new();
        let mut depth = subtree_refs(&trees[name], 1, &mut refs);
        for (id, pos, at) in refs {
            if let Some(start) = stack.iter().position(|s| *s == id) {
                let cycle: Vec<&str> = stack[start..].iter().copied().chain([id]).collect();
                return Err((pos, format!("recursive subtree: {}", cycle.join(" → "))));
            }
            if stack.len() >= MAX_TREE_DEPTH {
                return Err((
                    pos,
                    format!("subtrees nested more than {MAX_TREE_DEPTH} deep"),
                ));
            }
            depth = depth.max(at + visit(id, trees, stack, depths)?);
            if depth > MAX_TREE_DEPTH {
                return Err((pos, format!("the tree is nested {depth} nodes deep with its subtrees; at most {MAX_TREE_DEPTH}")));
            }
        }
        stack.pop();
        depths.insert(name, depth);
        Ok(depth)
    }
    let mut depths = BTreeMap::new();
    for name in trees.keys() {
        visit(name, trees, &mut Vec::new(), &mut depths)?;
    }
    Ok(())
}

/// Keys a tree reads or writes in its own scope.
fn keys_used(node: &NodeSpec, out: &mut BTreeSet<String>) {
    out.extend(node.pre.iter().map(|p| p.key.clone()));
    match &node.kind {
        NodeSpecKind::Control(_, children) => children.iter().for_each(|c| keys_used(c, out)),
        NodeSpecKind::SubTree { remap, .. } => {
            out.extend(remap.values().filter_map(|b| match b {
                Binding::Key(k) => Some(k.clone()),
                Binding::Literal(_) => None,
            }));
        }
        NodeSpecKind::Leaf(leaf) => {
            out.extend(leaf.outputs.values().cloned());
            out.extend(leaf.inputs.values().filter_map(|b| match b {
                Binding::Key(k) => Some(k.clone()),
                Binding::Literal(_) => None,
            }));
        }
    }
}

/// Fills in the remaps of the SubTrees written with `autoremap: true` (at `positions`): every key the
/// subtree uses, but those starting with `_` (private to it), is bound to the caller's key of the same
/// name, unless the SubTree remaps it itself. Called trees are filled in first, so a subtree that itself
/// autoremaps passes its callees' keys up. Recursion has been ruled out.
pub(super) fn expand_autoremaps(trees: &mut BTreeMap<String, NodeSpec>, positions: &BTreeSet<Pos>) {
    fn expand(
        id: &str,
        trees: &mut BTreeMap<String, NodeSpec>,
        positions: &BTreeSet<Pos>,
        done: &mut BTreeSet<String>,
    ) {
        if !done.insert(id.to_string()) {
            return;
        }
        let Some(mut tree) = trees.remove(id) else {
            return;
        };
        let mut callees = BTreeSet::new();
        called(&tree, &mut callees);
        for callee in &callees {
            expand(callee, trees, positions, done);
        }
        fill(&mut tree, trees, positions);
        trees.insert(id.to_string(), tree);
    }
    fn called(node: &NodeSpec, out: &mut BTreeSet<String>) {
        match &node.kind {
            NodeSpecKind::Control(_, children) => children.iter().for_each(|c| called(c, out)),
            NodeSpecKind::SubTree { id, .. } => {
                out.insert(id.clone());
            }
            NodeSpecKind::Leaf(_) => {}
        }
    }
    fn fill(node: &mut NodeSpec, trees: &BTreeMap<String, NodeSpec>, positions: &BTreeSet<Pos>) {
        let pos = node.pos;
        match &mut node.kind {
            NodeSpecKind::Control(_, children) => {
                children.iter_mut().for_each(|c| fill(c, trees, positions))
            }
            NodeSpecKind::SubTree { id, remap } if positions.contains(&pos) => {
                let mut used = BTreeSet::new();
                if let Some(callee) = trees.get(id.as_str()) {
                    keys_used(callee, &mut used);
                }
                for key in used.into_iter().filter(|k| !k.starts_with('_')) {
                    remap.entry(key.clone()).or_insert(Binding::Key(key));
                }
            }
            NodeSpecKind::SubTree { .. } | NodeSpecKind::Leaf(_) => {}
        }
    }
    let ids: Vec<String> = trees.keys().cloned().collect();
    let mut done = BTreeSet::new();
    for id in ids {
        expand(&id, trees, positions, &mut done);
    }
}

/// A remapped key the subtree never uses is almost always a typo.
pub(super) fn check_remaps(trees: &BTreeMap<String, NodeSpec>) -> Result<(), Fail> {
    fn walk(node: &NodeSpec, trees: &BTreeMap<String, NodeSpec>) -> Result<(), Fail> {
        match &node.kind {
            NodeSpecKind::Control(_, children) => children.iter().try_for_each(|c| walk(c, trees)),
            NodeSpecKind::SubTree { id, remap } => {
                let mut used = BTreeSet::new();
                keys_used(&trees[id], &mut used);
                for inner in remap.keys() {
                    if !used.contains(inner) {
                        return Err((node.pos, format!("remap of `{inner}`: subtree \"{id}\" uses no such key; its keys: {}", list(used.iter()))));
                    }
                }
                Ok(())
            }
            NodeSpecKind::Leaf(_) => Ok(()),
        }
    }
    trees.values().try_for_each(|t| walk(t, trees))
}

/// One read or write of a blackboard entry, for the type check.
struct KeyUse {
    key: String,
    ty: Ty,
    pos: Pos,
    write: bool,
    /// A read through a required input port.
    required: bool,
    /// A write: the port carries ground truth. A read: the node may read ground truth (it declares it).
    truth: bool,
    /// The node type, for messages.
    node: String,
}

/// Whose use of a key [`Walk::note`] records.
struct By<'a> {
    node: &'a str,
    truth: bool,
    /// A read through a required input port.
    required: bool,
}

/// Every reader of a blackboard entry must accept what its writers write, and writers must agree, across
/// subtree remaps, for the trees reachable from `main`.
pub(super) fn check_types(
    trees: &BTreeMap<String, NodeSpec>,
    main: &str,
    initial: &BTreeMap<String, (Value, Pos)>,
    registry: &Registry,
) -> Result<Vec<Fail>, Fail> {
    enum Source {
        Entry(String),
        Literal(Ty),
    }
    struct Walk<'a> {
        trees: &'a BTreeMap<String, NodeSpec>,
        registry: &'a Registry,
        uses: BTreeMap<String, Vec<KeyUse>>,
        instances: usize,
    }
    impl Walk<'_> {
        fn resolve(scope: &(String, BTreeMap<String, Source>), key: &str) -> Source {
            match scope.1.get(key) {
                Some(Source::Entry(e)) => Source::Entry(e.clone()),
                Some(Source::Literal(t)) => Source::Literal(*t),
                None => Source::Entry(format!("{}{key}", scope.0)),
            }
        }
        fn note(
            &mut self,
            scope: &(String, BTreeMap<String, Source>),
            key: &str,
            ty: Ty,
            pos: Pos,
            write: bool,
            by: By,
        ) -> Result<(), Fail> {
            match Self::resolve(scope, key) {
                Source::Entry(entry) => {
                    self.uses.entry(entry).or_default().push(KeyUse {
                        key: key.to_string(),
                        ty,
                        pos,
                        write,
                        required: by.required,
                        truth: by.truth,
                        node: by.node.to_string(),
                    });
                    Ok(())
                }
                Source::Literal(lit) if !write && !ty.accepts(lit) => Err((
                    pos,
                    format!("`{{{key}}}` is remapped to a {lit} literal, but this port takes {ty}"),
                )),
                Source::Literal(_) => Ok(()),
            }
        }
        fn walk(
            &mut self,
            node: &NodeSpec,
            scope: &(String, BTreeMap<String, Source>),
        ) -> Result<(), Fail> {
            for pre in &node.pre {
                let by = By {
                    node: pre.kind.attribute(),
                    truth: false,
                    required: true,
                };
                self.note(scope, &pre.key, Ty::Bool, node.pos, false, by)?;
            }
            match &node.kind {
                NodeSpecKind::Control(_, children) => {
                    children.iter().try_for_each(|c| self.walk(c, scope))
                }
                NodeSpecKind::Leaf(leaf) => {
                    let Some(manifest) = self.registry.manifest(&leaf.name) else {
                        return Ok(());
                    };
                    let reads_truth = self
                        .registry
                        .node_reads_ground_truth(manifest, &leaf.params);
                    for (port, binding) in &leaf.inputs {
                        if let (Binding::Key(key), Some(spec)) =
                            (binding, manifest.find_input(port))
                        {
                            let by = By {
                                node: &leaf.name,
                                truth: reads_truth,
                                required: spec.required,
                            };
                            self.note(scope, key, spec.ty, node.pos, false, by)?;
                        }
                    }
                    for (port, key) in &leaf.outputs {
                        if let Some(spec) = manifest.find_output(port) {
                            let by = By {
                                node: &leaf.name,
                                truth: spec.ground_truth,
                                required: false,
                            };
                            self.note(scope, key, spec.ty, node.pos, true, by)?;
                        }
                    }
                    Ok(())
                }
                NodeSpecKind::SubTree { id, remap } => {
                    self.instances += 1;
                    let mut inner = BTreeMap::new();
                    for (key, binding) in remap {
                        let source = match binding {
                            Binding::Key(outer) => Self::resolve(scope, outer),
                            Binding::Literal(v) => Source::Literal(v.ty()),
                        };
                        inner.insert(key.clone(), source);
                    }
                    let sub_scope = (format!("{id}#{}/", self.instances), inner);
                    self.walk(&self.trees[id], &sub_scope)
                }
            }
        }
    }
    let mut walk = Walk {
        trees,
        registry,
        uses: BTreeMap::new(),
        instances: 0,
    };
    for (key, (value, pos)) in initial {
        walk.uses.entry(key.clone()).or_default().push(KeyUse {
            key: key.clone(),
            ty: value.ty(),
            pos: *pos,
            write: true,
            required: false,
            truth: false,
            node: String::new(),
        });
    }
    walk.walk(&trees[main], &(String::new(), BTreeMap::new()))?;
    let mut warnings = Vec::new();
    for uses in walk.uses.values() {
        // A key nothing writes can only be read as missing: a run would fail there, after the robot moved.
        if !uses.iter().any(|u| u.write) {
            if let Some(r) = uses.iter().find(|u| u.required) {
                return Err((
                    r.pos,
                    format!(
                        "`{{{}}}` is read here but no node, initial blackboard value or remap writes it",
                        r.key
                    ),
                ));
            }
            if let Some(r) = uses.iter().find(|u| !u.write) {
                warnings.push((
                    r.pos,
                    format!(
                        "optional input `{{{}}}` is read here but no node, initial blackboard value or remap writes it",
                        r.key
                    ),
                ));
            }
        }
        // Ground truth connected to a node that, as configured, does not read it: harmless (the runtime
        // refuses the read), but a connection a robot's tree should not have.
        if uses.iter().any(|u| u.write && u.truth) {
            for r in uses.iter().filter(|u| !u.write && !u.truth) {
                let warning = (
                    r.pos,
                    format!(
                        "`{{{}}}` carries the simulator's ground truth, which {} here does not read as configured (it declares no use of it, nor names a model that reads it); disconnect it",
                        r.key, r.node
                    ),
                );
                // A subtree used twice would say it twice, at the same place.
                if !warnings.contains(&warning) {
                    warnings.push(warning);
                }
            }
        }
        let writers: Vec<&KeyUse> = uses.iter().filter(|u| u.write && u.ty != Ty::Any).collect();
        if let Some(first) = writers.first() {
            if let Some(other) = writers
                .iter()
                .find(|w| !first.ty.accepts(w.ty) && !w.ty.accepts(first.ty))
            {
                return Err((
                    other.pos,
                    format!(
                        "`{{{}}}` is written as {} here but as {} at {}",
                        other.key,
                        other.ty,
                        first.ty,
                        place_from(first.pos, other.pos)
                    ),
                ));
            }
        }
        for reader in uses.iter().filter(|u| !u.write) {
            if let Some(w) = writers.iter().find(|w| !reader.ty.accepts(w.ty)) {
                return Err((
                    reader.pos,
                    format!(
                        "`{{{}}}` is read as {} here but written as {} at {}",
                        reader.key,
                        reader.ty,
                        w.ty,
                        place_from(w.pos, reader.pos)
                    ),
                ));
            }
        }
    }
    Ok(warnings)
}
