//! `QuiltGrid`: the quilt's level grid (the planners' state) from depth and the quilt mask.

use tuck_api::{
    Camera, Context, DepthImage, Manifest, Mask, Node, NodeError, NodeResult, NodeType, Params,
    Status, Ty, Value, Workspace,
};
use tuck_scene::geometry::grid_from_depth;

/// The quilt's level grid (the planners' state) from the depth image and the quilt mask.
pub struct QuiltGrid;

impl NodeType for QuiltGrid {
    fn manifest() -> Manifest {
        Manifest::action(
            "QuiltGrid",
            "the quilt's 64×64 level grid from depth and its mask",
        )
        .input("depth", Ty::Depth, "depth image")
        .input("quilt_mask", Ty::Mask, "the quilt")
        .input("camera", Ty::Camera, "the camera")
        .input("workspace", Ty::Workspace, "the bed the grid covers")
        .output("grid", Ty::Grid, "levels 0..31 (0: no quilt)")
    }
    fn create(_: &Params) -> Result<Self, NodeError> {
        Ok(QuiltGrid)
    }
}

impl Node for QuiltGrid {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let depth: DepthImage = ctx.input("depth")?;
        let quilt: Mask = ctx.input("quilt_mask")?;
        let camera: Camera = ctx.input("camera")?;
        let ws: Workspace = ctx.input("workspace")?;
        let grid = grid_from_depth(&depth, &quilt, &camera, &ws).map_err(NodeError::Data)?;
        ctx.output("grid", Value::Grid(grid))?;
        Ok(Status::Success)
    }
}
