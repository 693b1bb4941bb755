//! Raw scene structs. PENDING (scene helper).
