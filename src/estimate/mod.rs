//! Fast estimators. PENDING.
