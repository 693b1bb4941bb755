//! Event engine. PENDING.
