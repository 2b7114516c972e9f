//! Panics never cross the plugin boundary: every node, backend, model and planner a registrar hands out is
//! wrapped so each call runs under `catch_unwind` in code monomorphised inside the plugin.

use super::*;

/// Runs `f`, turning a panic into its message. Used on the plugin side of every boundary call.
pub fn guard<R>(f: impl FnOnce() -> R) -> Result<R, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|payload| {
        payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "panic with a non-text payload".into())
    })
}

/// Runs a plugin's `register` under the guard; used by [`declare_plugin!`].
pub fn guarded_register(
    registrar: &mut Registrar,
    register: RegisterFn,
) -> Result<(), RegisterError> {
    guard(|| register(registrar)).map_err(RegisterError::Panic)?
}

/// Wraps a node, backend or model so that each call runs under [`guard`].
pub struct Guarded<T>(pub T);

impl<N: Node> Node for Guarded<N> {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        guard(|| self.0.on_start(ctx)).map_err(NodeError::Panic)?
    }
    fn on_running(&mut self, ctx: &mut dyn Context) -> NodeResult {
        guard(|| self.0.on_running(ctx)).map_err(NodeError::Panic)?
    }
    fn on_halted(&mut self, ctx: &mut dyn Context) -> Result<(), NodeError> {
        guard(|| self.0.on_halted(ctx)).map_err(NodeError::Panic)?
    }
    fn uses(&self) -> Vec<(crate::Refers, String)> {
        guard(|| self.0.uses()).unwrap_or_default()
    }
}

impl<B: Backend> Backend for Guarded<B> {
    fn name(&self) -> &str {
        self.0.name()
    }
    fn observe(&mut self) -> Result<Observation, BackendError> {
        guard(|| self.0.observe()).map_err(BackendError::Panic)?
    }
    fn start(&mut self, m: &Manipulation) -> Result<(), BackendError> {
        guard(|| self.0.start(m)).map_err(BackendError::Panic)?
    }
    fn poll(&mut self) -> Result<Motion, BackendError> {
        guard(|| self.0.poll()).map_err(BackendError::Panic)?
    }
    fn stop(&mut self) -> Result<(), BackendError> {
        guard(|| self.0.stop()).map_err(BackendError::Panic)?
    }
    fn episode_report(&mut self) -> std::collections::BTreeMap<String, crate::value::Value> {
        guard(|| self.0.episode_report()).unwrap_or_default()
    }
    fn forward_model(&mut self) -> Option<Box<dyn ForwardModel>> {
        guard(|| self.0.forward_model()).ok().flatten()
    }
}

impl<M: ForwardModel> ForwardModel for Guarded<M> {
    fn name(&self) -> &str {
        self.0.name()
    }
    fn encode(&mut self, state: &Grid) -> Result<Latent, ModelError> {
        guard(|| self.0.encode(state)).map_err(ModelError::Panic)?
    }
    fn manipulate(&mut self, l: &[Latent], a: &[GridAction]) -> Result<Vec<Latent>, ModelError> {
        guard(|| self.0.manipulate(l, a)).map_err(ModelError::Panic)?
    }
    fn decode(&mut self, l: &[Latent]) -> Result<Vec<LevelMap>, ModelError> {
        guard(|| self.0.decode(l)).map_err(ModelError::Panic)?
    }
    fn predict(
        &mut self,
        state: &Latent,
        plans: &[Vec<GridAction>],
    ) -> Result<Vec<LevelMap>, ModelError> {
        guard(|| self.0.predict(state, plans)).map_err(ModelError::Panic)?
    }
}

impl<M: PoseModel> PoseModel for Guarded<M> {
    fn name(&self) -> &str {
        self.0.name()
    }
    fn detect(&mut self, frame: &Frame) -> Result<Option<Keypoints>, ModelError> {
        guard(|| self.0.detect(frame)).map_err(ModelError::Panic)?
    }
}

impl<S: SegmentModel> SegmentModel for Guarded<S> {
    fn name(&self) -> &str {
        self.0.name()
    }
    fn segment(&mut self, frame: &Frame, prompt: &Prompt) -> Result<Mask, SegmentFailure> {
        guard(|| self.0.segment(frame, prompt))
            .map_err(|m| SegmentFailure::Failed(format!("panicked: {m}")))?
    }
    fn segment_thin_layer(
        &mut self,
        frame: &Frame,
        prompt: &Prompt,
    ) -> Result<Mask, SegmentFailure> {
        guard(|| self.0.segment_thin_layer(frame, prompt))
            .map_err(|m| SegmentFailure::Failed(format!("panicked: {m}")))?
    }
}

impl<P: Planner> Planner for Guarded<P> {
    fn name(&self) -> &str {
        self.0.name()
    }
    fn plan(
        &mut self,
        problem: &SpreadingProblem,
        model: &mut dyn ForwardModel,
    ) -> Result<SpreadingPlan, ModelError> {
        guard(|| self.0.plan(problem, model)).map_err(ModelError::Panic)?
    }
}
