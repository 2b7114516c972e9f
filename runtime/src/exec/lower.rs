//! Lowering a validated tree onto bonsai-bt: leaves and engine-run control nodes become slots ticked through
//! `Act::Tick`; Sequence, Fallback and the decorators become bonsai's own nodes, bracketed by `Act::Enter`
//! and `Act::Exit` markers so observers see them start and finish too; a node with pre-conditions is
//! wrapped in a Guard slot.

use super::context::{Bindings, Blackboard, Resolved};
use super::{control, Act, Child, ControlSlot, NodeId, Slot, SlotKind};
use crate::error::LoadError;
use crate::registry::Registry;
use crate::tree::syntax::Pos;
use crate::tree::{Binding, Control, NodeSpec, NodeSpecKind, TreeFile};
use bonsai_bt::{Behavior, BT};
use std::collections::BTreeMap;
use tuck_api::Refers;

pub(super) struct Scope {
    /// Prefix of the scope's entry names: empty for the main tree, `id#n/` for a subtree instance.
    pub prefix: String,
    pub remap: BTreeMap<String, Resolved>,
}

pub(super) struct Lowering<'a, 'r> {
    pub tree: &'a TreeFile,
    pub registry: &'r Registry,
    pub slots: Vec<Slot>,
    pub blackboard: Blackboard,
    pub instances: BTreeMap<String, usize>,
    /// What each leaf said it will use, with the leaf's position and name: built before the first tick.
    pub uses: Vec<(Pos, String, Refers, String)>,
}

impl<'r> Lowering<'_, 'r> {
    fn error(&self, pos: Pos, message: String) -> LoadError {
        LoadError {
            file: self.tree.path.clone(),
            pos,
            message,
        }
    }

    /// `spec` as a bonsai behaviour; its slots are appended in tree order (a node's descendants after it).
    pub(super) fn lower(
        &mut self,
        spec: &NodeSpec,
        path: &str,
        scope: &Scope,
    ) -> Result<Behavior<Act>, LoadError> {
        if spec.pre.is_empty() {
            return self.lower_node(spec, path, scope);
        }
        // The guard takes the node's path but is not observed: its checks are the node's attributes.
        let id = self.slots.len();
        let guards = spec
            .pre
            .iter()
            .map(|p| self.resolve(scope, &p.key))
            .collect();
        self.slots.push(Slot {
            path: path.to_string(),
            end: id + 1,
            running: false,
            kind: SlotKind::Control(ControlSlot {
                control: Control::Guard(spec.pre.clone()),
                children: Vec::new(),
                state: control::State::Idle,
                guards,
            }),
        });
        let start = self.slots.len();
        let behavior = self.lower_node(spec, path, scope)?;
        let end = self.slots.len();
        let slot = &mut self.slots[id];
        slot.end = end;
        if let SlotKind::Control(c) = &mut slot.kind {
            c.children = vec![Child {
                bt: Some(BT::new(behavior, ())),
                start,
                end,
            }];
        }
        Ok(Behavior::Action(Act::Tick(id)))
    }

    /// A bonsai-run composite: a slot observers see through the markers around `inner`.
    fn composite(&mut self, path: &str) -> NodeId {
        let id = self.slots.len();
        self.slots.push(Slot {
            path: path.to_string(),
            end: id + 1,
            running: false,
            kind: SlotKind::Composite,
        });
        id
    }

    /// `inner` bracketed: Enter, then inner, then Exit(success); when inner fails, Exit(failure).
    fn bracketed(&mut self, id: NodeId, inner: Behavior<Act>) -> Behavior<Act> {
        self.slots[id].end = self.slots.len();
        Behavior::Select(vec![
            Behavior::Sequence(vec![
                Behavior::Action(Act::Enter(id)),
                inner,
                Behavior::Action(Act::Exit(id, true)),
            ]),
            Behavior::Action(Act::Exit(id, false)),
        ])
    }

    fn lower_node(
        &mut self,
        spec: &NodeSpec,
        path: &str,
        scope: &Scope,
    ) -> Result<Behavior<Act>, LoadError> {
        match &spec.kind {
            NodeSpecKind::Leaf(leaf) => {
                let id = self.slots.len();
                let Some(entry) = self.registry.nodes.get(&leaf.name) else {
                    return Err(self.error(spec.pos, format!("unknown node `{}`", leaf.name)));
                };
                let node = (entry.factory)(&leaf.params, self.registry).map_err(|e| {
                    self.error(spec.pos, format!("cannot build {}: {e}", leaf.name))
                })?;
                for (kind, name) in node.uses() {
                    self.uses.push((spec.pos, leaf.name.clone(), kind, name));
                }
                let mut inputs = BTreeMap::new();
                for (port, binding) in &leaf.inputs {
                    let resolved = match binding {
                        Binding::Literal(v) => Resolved::Literal(v.clone()),
                        Binding::Key(key) => self.resolve(scope, key),
                    };
                    inputs.insert(port.clone(), resolved);
                }
                let mut outputs = BTreeMap::new();
                for (port, key) in &leaf.outputs {
                    match self.resolve(scope, key) {
                        Resolved::Entry(e) => {
                            outputs.insert(port.clone(), e);
                        }
                        Resolved::Literal(_) => {
                            return Err(self.error(spec.pos, format!("output `{port}` writes `{{{key}}}`, which the enclosing SubTree remaps to a literal")));
                        }
                    }
                }
                for (port, &e) in &outputs {
                    if entry
                        .manifest
                        .find_output(port)
                        .is_some_and(|p| p.ground_truth)
                    {
                        self.blackboard.truth.insert(e);
                    }
                }
                let bindings = Bindings {
                    manifest: entry.manifest.clone(),
                    inputs,
                    outputs,
                    reads_ground_truth: self
                        .registry
                        .node_reads_ground_truth(&entry.manifest, &leaf.params),
                };
                self.slots.push(Slot {
                    path: path.to_string(),
                    end: id + 1,
                    running: false,
                    kind: SlotKind::Leaf { node, bindings },
                });
                Ok(Behavior::Action(Act::Tick(id)))
            }
            NodeSpecKind::SubTree { id, remap } => {
                let n = self.instances.entry(id.clone()).or_insert(0);
                *n += 1;
                let prefix = format!("{id}#{n}/");
                let mut inner = BTreeMap::new();
                for (key, binding) in remap {
                    let resolved = match binding {
                        Binding::Literal(v) => Resolved::Literal(v.clone()),
                        Binding::Key(outer) => self.resolve(scope, outer),
                    };
                    inner.insert(key.clone(), resolved);
                }
                let sub_scope = Scope {
                    prefix,
                    remap: inner,
                };
                let Some(sub) = self.tree.trees.get(id) else {
                    return Err(self.error(spec.pos, format!("unknown subtree \"{id}\"")));
                };
                self.lower(sub, &format!("{path}:{id}"), &sub_scope)
            }
            NodeSpecKind::Control(control, children) => {
                let label = |i: usize, c: &NodeSpec| match &c.name {
                    Some(name) => format!("{path}/{name}"),
                    None => format!("{path}/{}[{i}]", spec_name(c)),
                };
                let only = |c: &NodeSpec| match &c.name {
                    Some(name) => format!("{path}/{name}"),
                    None => format!("{path}/{}", spec_name(c)),
                };
                let native = |kids: Vec<Behavior<Act>>| match control {
                    Control::Sequence => Some(Behavior::Sequence(kids)),
                    Control::Fallback => Some(Behavior::Select(kids)),
                    _ => None,
                };
                match control {
                    Control::Sequence | Control::Fallback => {
                        let id = self.composite(path);
                        let mut kids = Vec::new();
                        for (i, c) in children.iter().enumerate() {
                            kids.push(self.lower(c, &label(i, c), scope)?);
                        }
                        let inner = native(kids).unwrap_or_else(|| unreachable!());
                        Ok(self.bracketed(id, inner))
                    }
                    Control::Inverter | Control::ForceSuccess | Control::ForceFailure => {
                        let id = self.composite(path);
                        let child =
                            Box::new(self.lower(&children[0], &only(&children[0]), scope)?);
                        let inner = match control {
                            Control::Inverter => Behavior::Invert(child),
                            Control::ForceSuccess => Behavior::AlwaysSucceed(child),
                            _ => Behavior::Invert(Box::new(Behavior::AlwaysSucceed(child))),
                        };
                        Ok(self.bracketed(id, inner))
                    }
                    _ => {
                        let id = self.slots.len();
                        self.slots.push(Slot {
                            path: path.to_string(),
                            end: id + 1,
                            running: false,
                            kind: SlotKind::Control(ControlSlot {
                                control: control.clone(),
                                children: Vec::new(),
                                state: control::State::Idle,
                                guards: Vec::new(),
                            }),
                        });
                        let mut kids = Vec::new();
                        let single = children.len() == 1
                            && !matches!(
                                control,
                                Control::ReactiveSequence
                                    | Control::ReactiveFallback
                                    | Control::Parallel { .. }
                                    | Control::IfThenElse
                                    | Control::WhileDoElse
                                    | Control::SequenceWithMemory
                                    | Control::TryCatch { .. }
                            );
                        for (i, c) in children.iter().enumerate() {
                            let start = self.slots.len();
                            let child_path = if single { only(c) } else { label(i, c) };
                            let behavior = self.lower(c, &child_path, scope)?;
                            kids.push(Child {
                                bt: Some(BT::new(behavior, ())),
                                start,
                                end: self.slots.len(),
                            });
                        }
                        let end = self.slots.len();
                        let slot = &mut self.slots[id];
                        slot.end = end;
                        if let SlotKind::Control(c) = &mut slot.kind {
                            c.children = kids;
                        }
                        Ok(Behavior::Action(Act::Tick(id)))
                    }
                }
            }
        }
    }

    fn resolve(&mut self, scope: &Scope, key: &str) -> Resolved {
        match scope.remap.get(key) {
            Some(r) => r.clone(),
            None => Resolved::Entry(self.blackboard.intern(format!("{}{key}", scope.prefix))),
        }
    }
}

pub(super) fn spec_name(spec: &NodeSpec) -> String {
    match &spec.kind {
        NodeSpecKind::Leaf(l) => l.name.clone(),
        NodeSpecKind::Control(c, _) => c.name().to_string(),
        NodeSpecKind::SubTree { .. } => "SubTree".to_string(),
    }
}
