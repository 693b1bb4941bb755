//! Output writers. PENDING.
