//! Validation. PENDING (scene helper).
