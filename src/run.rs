//! One run effect. PENDING.
