use tuck_api::{
    Context, Manifest, Node, NodeError, NodeResult, NodeType, Params, Status, Ty, Value,
};

/// Takes one RGB-D observation from the backend and puts it on the blackboard.
pub struct Observe;

impl Observe {
    pub const RGB: &'static str = "rgb";
    pub const DEPTH: &'static str = "depth";
    pub const CAMERA: &'static str = "camera";
    pub const WORKSPACE: &'static str = "workspace";
    pub const TRUTH: &'static str = "truth";
}

impl NodeType for Observe {
    fn manifest() -> Manifest {
        Manifest::action(
            "Observe",
            "one RGB-D frame from the backend, with its camera and workspace",
        )
        .output(Self::RGB, Ty::Rgb, "colour image")
        .output(Self::DEPTH, Ty::Depth, "depth image, metres")
        .output(
            Self::CAMERA,
            Ty::Camera,
            "intrinsics and pose of the camera",
        )
        .output(
            Self::WORKSPACE,
            Ty::Workspace,
            "the bed workspace the grid covers",
        )
        .output(
            Self::TRUTH,
            Ty::Map,
            "ground truth, only from backends that have it (the simulator); for *.sim models",
        )
        // Only nodes that declare reading ground truth may read what this writes.
        .ground_truth_output()
    }

    fn create(_: &Params) -> Result<Self, NodeError> {
        Ok(Observe)
    }
}

impl Node for Observe {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let obs = ctx.backend()?.observe()?;
        ctx.output(Self::RGB, obs.rgb)?;
        ctx.output(Self::DEPTH, obs.depth)?;
        ctx.output(Self::CAMERA, obs.camera)?;
        ctx.output(Self::WORKSPACE, Value::Workspace(obs.workspace))?;
        ctx.output(Self::TRUTH, obs.ground_truth)?;
        Ok(Status::Success)
    }
}
