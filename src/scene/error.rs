//! Scene errors. PENDING (scene helper).
