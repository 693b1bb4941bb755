//! Scene errors. PENDING (scene helper).
/// Placeholder until the scene helper lands the real type.
#[derive(Debug)]
pub struct SceneError;
